"""Brax control with PGPE-optimized plasticity: ant directions, half-cheetah velocities,
UR5e reaching (docs/tutorials/04-control.md)."""

# names the command line needs without importing JAX or Brax
TASKS = ("ant_dir", "halfcheetah_vel", "ur5e_reach")
BACKENDS = ("spring", "generalized", "positional", "mjx")
CONTROLLERS = ("plastic", "weights")
COEFFICIENT_FORMS = ("synapse", "factored")   # how PGPE searches the rule: policy.SearchSpace
FEATURE_SIZE = {"ant_dir": 2, "halfcheetah_vel": 1, "ur5e_reach": 3}   # target encodings appended to the input
