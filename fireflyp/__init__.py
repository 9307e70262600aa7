"""FireFly-P: spiking networks with learned on-chip plasticity, from FP16 golden model to RTL."""

__version__ = "0.1.0"
