"""MNIST 784-1024-10 with learned plasticity."""

from .data import MnistDataError, mnist_arrays, mnist_dataset, mnist_root, pixels_fp16

__all__ = ["MnistDataError", "mnist_arrays", "mnist_dataset", "mnist_root", "pixels_fp16"]
