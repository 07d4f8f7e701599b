"""The ``lgn`` trainer on top of the shards (PyTorch, an optional dependency)."""
