//! Stage 3: scenario IR -> cell grid, priors P_O and P_R, sensor poses and the per-sensor incidence of cells in depth slices.
