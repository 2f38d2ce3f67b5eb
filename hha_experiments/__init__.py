"""The experiments: drive the plant FMU with the control law and look at the outcome.

Above ``hha_ctrl`` and ``fmu`` in the layer order; below ``dashboard`` and ``hha_cli``.
Modules: ``results`` (row layout, CSV), ``fmu_session`` (one host-side FMU session),
``cosim`` (the co-simulation master), ``ssp_master``, ``metrics``, ``figures``,
``progress``, ``settings``, ``claims``, ``sweep/`` (spec, run, table, report), ``tune/``,
``bench/`` (one module per measurement, the report and its text; with ``fixtures/``).
"""
