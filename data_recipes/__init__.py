"""Recipes that turn sources (GNU Go, SGF, PyBullet) into WebDataset shards."""
