"""The numpy implementations of the per-step lateral work as they were before the compiled
kernels (latcosim/kernels.py), kept unchanged as the reference the kernel tests compare with
(tests/unit/test_kernels.py). Not used by the product."""
