"""Evaluation against the truth, after the fact: per-case comparisons, long
truth-only records, the report across cases and the paper's numbers."""
__all__: list[str] = []
