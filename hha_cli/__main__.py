"""``python -m hha_cli`` = ``hha``."""

from hha_cli import main

raise SystemExit(main())
