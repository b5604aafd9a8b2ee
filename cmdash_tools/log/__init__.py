"""MCAP logs of every onboard stage over a run (record.py, layers.py, schemas.py) and their export."""
