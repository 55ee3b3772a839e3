"""Benchmark scripts: speed of the kernel, optimiser comparisons."""
