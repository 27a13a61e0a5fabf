"""The paper's algorithms on plain arrays: DLT calibration, GA refinement,
the improved KLT, pixels to metres (and the modal expansion), FDD/EFDD modal
identification and the twin's exhaustive search. Their arguments are
explicit; defaults come from the schema through :mod:`trussnb.stages`."""
__all__: list[str] = []
