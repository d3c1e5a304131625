"""drake_mm: adaptive unified motion control of mobile manipulators on Drake.

An implementation of Andaluz, Roberti, Toibero & Carelli, "Adaptive unified
motion control of mobile manipulators", Control Engineering Practice 20
(2012) 1337-1352.  The paper's math lives in :mod:`drake_mm.control.laws` as plain
numpy functions; the blocks of its Figs. 4 and 7 are pydrake LeafSystems in
:mod:`drake_mm.control.systems`.
"""

__version__ = "0.1.0"
