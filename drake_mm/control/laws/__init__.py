"""The paper's equations as plain functions of numpy arrays (no Drake)."""
