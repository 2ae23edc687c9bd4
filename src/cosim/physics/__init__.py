"""Pure numpy/scipy physics of the gear-shaft-bearing system (no FMI here).

Modules: ``bearing`` (short journal bearing), ``shaft`` (Timoshenko elements),
``gear`` (spur pair thin-slice mesh), ``newmark`` (time integration),
``structure`` (assembly of the paper's system).
"""
