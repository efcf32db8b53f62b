"""Tools that fit a classical policy to a user's own scenario: the best single open-loop schedule on
a dispersed benchmark (:mod:`agents.design.single_schedule`), the nominal open-loop optimum
(:mod:`agents.design.optimize_open_loop`) and the drag-scheduled table
(:mod:`agents.design.fit_scheduled`)."""
