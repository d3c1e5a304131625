"""The paper's equations as plain functions (numpy floats and pydrake.symbolic expressions; no Drake systems)."""
