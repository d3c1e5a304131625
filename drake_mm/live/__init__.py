"""Live runs: the closed loop driven from the browser in real time (``drake-mm live``).

A live run is a normal run (:func:`drake_mm.pipeline.run.run_scenario`: the folder's
lock, the staging folder, the log, the summary and the figures written on every stop)
whose ``reference`` block reads the page's sliders and buttons through Meshcat, or a
script of timed interactions replayed headless.

- :mod:`~drake_mm.live.controls`: the controls (sliders and buttons) and the scripts;
- :mod:`~drake_mm.live.interactions`: where the interactions come from (the page or a
  script), through one interface;
- :mod:`~drake_mm.live.reference`: the ``reference`` block (point, trajectory, path);
- :mod:`~drake_mm.live.obstacles`: obstacles dropped and cleared in the scene graph;
- :mod:`~drake_mm.live.scene`: what the page draws beside the robot;
- :mod:`~drake_mm.live.driver`: the real-time loop and the run's live outputs.
"""
