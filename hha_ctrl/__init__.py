"""Controllers (SMC, SMC-ESO, FSMC-ESO), observer, fuzzy scheduler, co-simulation loop."""
