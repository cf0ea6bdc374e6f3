"""A state module whose ``__getattr__`` raises for every missing name."""


def __getattr__(name):
    raise RuntimeError(f"no attribute games here ({name})")
