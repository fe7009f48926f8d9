//! Stage 5: the linearly constrained derivative-free search for the placement s*.
