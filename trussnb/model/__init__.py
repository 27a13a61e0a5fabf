"""The structure a user knows: the nominal truss, its FE model and the FE prior."""
__all__: list[str] = []
