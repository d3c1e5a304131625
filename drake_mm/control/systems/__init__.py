"""The blocks of the paper's Figs. 4 and 7 as Drake systems, one per block, named as in the paper."""
