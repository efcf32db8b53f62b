import json, sys, time
from agents.design.fit_scheduled import optimum_members
seeds=json.load(open("runs/edge/uncovered.json"))
sense=float(sys.argv[1]); budget=int(sys.argv[2])
t=time.time()
out=optimum_members(seeds, sense, budget=budget, progress=False)
json.dump({"sense":sense,"budget":budget,"wall_s":time.time()-t,"optima":out}, open(f"runs/edge/opt_{int(sense)}_{budget}.json","w"))
print(sum(o["feasible"] for o in out), len(out), time.time()-t)
