"""hdmpjax: dynamic movement primitives learned and generalised by hierarchical deep RL in JAX."""

__version__ = "0.1.0"
