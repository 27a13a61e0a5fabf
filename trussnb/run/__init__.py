"""Running it: the papermill batch and the ``python -m trussnb`` command line."""
__all__: list[str] = []
