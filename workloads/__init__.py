"""Workloads run on FireFly-P: MNIST plasticity learning and Brax control."""
