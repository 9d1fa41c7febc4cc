"""The research API: the simulator of the hexapod runner and its periodic orbits
(:mod:`~hexrun_gym.research.simulator`), parameter studies over grids
(:mod:`~hexrun_gym.research.sweep`) and the paper's figures (:mod:`~hexrun_gym.research.paper`).
It does not import the evaluation layer (:mod:`hexrun_gym.eval`) or the command line."""
