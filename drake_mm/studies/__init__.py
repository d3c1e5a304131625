"""Studies made of many runs: the fault table, the identification of chi."""
