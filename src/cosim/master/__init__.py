"""The co-simulation master: couples a structure FMU and bearing FMUs at every
Newmark step (DESIGN §4). Couplings, convergence criteria and predictors are
separate small pieces, chosen by name."""
