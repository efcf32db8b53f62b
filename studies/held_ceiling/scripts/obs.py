import numpy as np
from tether_env.envs.aerocapture import TetherAerocaptureEnv
for ds in (0.9, 1.0, 1.1):
    env=TetherAerocaptureEnv(scenario="control_benchmark_v1", model="lumped", action_mode="rate", dispersions="none", overrides={"atmosphere.density_scale": ds})
    _,info=env.reset(seed=0); u=env.unwrapped
    m=u.measurements(); e0=m["specific_energy_J_kg"]; out=[]
    for k in range(200):
        _,_,te,tr,info=env.step(u.command_to_action(0.0)); m=u.measurements()
        if (k+1)%25==0: out.append((k+1, round(e0-m["specific_energy_J_kg"],4), round(m["probe_altitude_m"]/1e3,1), round(m["tension_reel_N"],2)))
    print(ds, out)
