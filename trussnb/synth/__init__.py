"""The synthetic world (stage 00): the as-built, damaged truss under ambient load
(the truth), the camera and the rendered video — the physics-based graphics
model that stands in for the paper's unpublished videos."""
__all__: list[str] = []
