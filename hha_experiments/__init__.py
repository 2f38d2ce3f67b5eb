"""The experiments: drive the plant FMU with the control law and look at the outcome.

Above the control law (``hha_ctrl``'s root modules) and the ``fmu`` package in the layer
order; below ``dashboard`` and ``hha_cli``. Modules: ``results`` (row layout, CSV),
``cosim`` (the co-simulation master), ``metrics``, ``figures``, ``progress``, ``sweep/``
(spec, run, table, report), ``bench`` (with ``fixtures/``), ``commands``.
"""
