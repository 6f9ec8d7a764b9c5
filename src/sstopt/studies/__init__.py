"""Studies built on the model and the solvers: Table 1, Table 2, sensitivities, sweeps."""
