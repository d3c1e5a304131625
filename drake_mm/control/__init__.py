"""The controller of the paper: its laws (plain functions) and its blocks (Drake systems)."""
