"""The MNIST network configuration (no torch needed to import it)."""

from fireflyp.config import NetworkConfig

# 784-1024-10, LIF hidden layer, linear (psum) readout, λ = v_th = 0.5, v_reset = 0
MNIST_NET = NetworkConfig(sizes=[784, 1024, 10], neurons=["lif", "linear"], lam=0.5, v_th=0.5, v_reset=0.0)
