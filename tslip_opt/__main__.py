"""``python -m tslip_opt`` runs the CLI."""
from .cli import main

raise SystemExit(main())
