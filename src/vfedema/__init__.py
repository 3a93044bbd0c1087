"""vfedema: multi-time-scale FE model of vocal fold edema progression (CGS units)."""

__version__ = "0.1.0"


def enable_x64() -> None:
    """Switch JAX to float64, which every vfedema kernel needs. Idempotent."""
    import jax

    jax.config.update("jax_enable_x64", True)
