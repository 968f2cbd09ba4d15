"""Entry points of the DVC stages: `python -m stages.<stage> <task> [<backbone>]`."""
