"""safe-curricula: safe curriculum learning for constrained RL."""
__version__ = "0.1.0"
