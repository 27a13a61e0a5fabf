"""Inputs and outputs: paths, the parameter schema, dataset conventions, video,
and the case folder (its file names and the points-CSV reader)."""
__all__: list[str] = []
