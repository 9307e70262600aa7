"""Brax control with PGPE-optimized plasticity: ant directions, half-cheetah velocities,
UR5e reaching (docs/tutorials/04-control.md)."""

# names the command line needs without importing JAX or Brax
TASKS = ("ant_dir", "halfcheetah_vel", "ur5e_reach")
BACKENDS = ("spring", "generalized", "positional", "mjx")
CONTROLLERS = ("plastic", "weights")
