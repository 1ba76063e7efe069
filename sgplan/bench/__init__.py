"""Experiments of the paper, reproduced: relaxed vs direct encodings at office and city scale."""
