"""Design tool: search a finger's parameters by its grasp-state plane (paper sect. 3.2, 4).

Floor 4, beside the replay: it reads the node's parameter files and builds every finger
through :mod:`grasp_state_monitor.supervision.parameters`, so a design is a set of parameter
values the node and the replay start on unchanged.

* :mod:`~grasp_state_monitor.design.space`: design variables (``--vary``), constraints,
  objectives and contact distributions, parsed and checked, with :class:`DesignError`;
* :mod:`~grasp_state_monitor.design.planes`: the one adapter to the plane code (the only
  module here that computes planes and forces);
* :mod:`~grasp_state_monitor.design.evaluate`: one design's objectives, feasibility and
  reason (the task that runs on a worker);
* :mod:`~grasp_state_monitor.design.engines`: local processes or a Dask cluster;
* :mod:`~grasp_state_monitor.design.search`: NSGA-II (pymoo) over the design variables;
* :mod:`~grasp_state_monitor.design.outputs`: ``designs.csv``, ``front.csv``,
  ``summary.json`` and ``best.yaml``;
* :mod:`~grasp_state_monitor.design.proof`: the MuJoCo check of a design on random starts.

The objectives themselves are numerical core work: :mod:`grasp_state_monitor.core.design`.
"""

from grasp_state_monitor.design.space import DesignError

__all__ = ['DesignError']
