"""videoworld: a runnable reproduction of VideoWorld (Ren et al., CVPR 2025)."""

__version__ = "0.1.0"
