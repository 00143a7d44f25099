"""Inverse Dynamics Model (supplement A): predicted frame + LDM codes -> action (Go move, robot action)."""
