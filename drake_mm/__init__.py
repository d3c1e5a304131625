"""drake_mm: adaptive unified motion control of mobile manipulators on Drake.

An implementation of Andaluz, Roberti, Toibero & Carelli, "Adaptive unified
motion control of mobile manipulators", Control Engineering Practice 20
(2012) 1337-1352.  The paper's math lives once in :mod:`drake_mm.control.laws`, as
plain functions that run on numpy floats and on ``pydrake.symbolic`` expressions; the
blocks of its Figs. 4 and 7 are the systems of :mod:`drake_mm.control.systems` and
:mod:`drake_mm.robot`, and :func:`drake_mm.pipeline.station.build_station` wires them
into one diagram per scenario.
"""

__version__ = "0.1.0"
