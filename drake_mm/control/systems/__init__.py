"""pydrake LeafSystems, one per block of the paper's Figs. 4 and 7."""
