"""The servo task without Drake, and what both loops share.

- :mod:`.planning`: :func:`~.planning.plan_task`, the method before the arm moves
  (reconstruction, its check, the two planning stages, the timing law);
- :mod:`.task`: the control law and the supervisor a scenario gives a run;
- :mod:`.supervisor`: when a run ends and with which status (one definition for both loops);
- :mod:`.true_camera`: the ground truth the method never sees (projection, ray casting);
- :mod:`.plan_truth`: that ground truth along a plan (the marks hidden or outside the
  image at each planned pose), how a plan is judged;
- :mod:`.records`: the per-frame log and the result of a run;
- :mod:`.ideal_loop`: :func:`~.ideal_loop.run_ideal`, the closed loop with the ideal camera
  and the paper's ideal velocity-controlled robot, no Drake (the Drake diagram is
  :mod:`ivs_drake.drake`).
"""
