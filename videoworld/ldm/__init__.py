"""Latent Dynamics Model stage (supplement Alg. 1): clips of 1+H frames -> H FSQ codes of the change."""
