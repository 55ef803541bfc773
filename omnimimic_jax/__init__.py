"""omnimimic-jax: style-preserving omnidirectional quadruped locomotion (OmniMimic) in JAX."""

__version__ = "0.1.0"
