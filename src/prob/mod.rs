//! Stage 4: slice and cell probabilities, fusion over sensors, and the cost J(s).
