"""dmpmanifold: learn the manifold of task and DMP meta parameters, adapt motions at run time.

The layout is the data flow: a generic core that knows no task, then the robot, then one
package per task (imports only go down)::

    dmp -> data -> analysis -> estimators -> core -> study  |  robots  |  tasks/throw, tasks/strike

Public names are imported lazily so that ``import dmpmanifold`` stays fast and does not
load PyTorch or MuJoCo until a network or the engine is used.
"""

from __future__ import annotations

from ._lazy import lazy_exports

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # errors
    "DmpManifoldError": "dmpmanifold.errors",
    "ValidationError": "dmpmanifold.errors",
    "OutOfRangeError": "dmpmanifold.errors",
    "ModelFileError": "dmpmanifold.errors",
    "TimePrecisionWarning": "dmpmanifold.errors",
    "CoarseStepWarning": "dmpmanifold.errors",
    "UnitSlipWarning": "dmpmanifold.errors",
    # motion core
    "DMP": "dmpmanifold.dmp.dmp",
    "Rollout": "dmpmanifold.dmp.rollout",
    "TDMP": "dmpmanifold.dmp.tdmp",
    "PoseDMP": "dmpmanifold.dmp.pose",
    "PoseRollout": "dmpmanifold.dmp.pose",
    "OrientationDMP": "dmpmanifold.dmp.orientation",
    "OnlineDMP": "dmpmanifold.dmp.online",
    "sphere_avoidance": "dmpmanifold.dmp.coupling",
    "point_obstacle_avoidance": "dmpmanifold.dmp.coupling",
    # the throwing task
    "ThrowConfig": "dmpmanifold.tasks.throw.throw",
    "ThrowingTask": "dmpmanifold.tasks.throw.throw",
    "ThrowResult": "dmpmanifold.tasks.throw.simulate",
    "simulate_throws": "dmpmanifold.tasks.throw.simulate",
    "HP6": "dmpmanifold.robots.hp6",
    # data
    "read_table": "dmpmanifold.data.tables",
    "write_table": "dmpmanifold.data.tables",
    "simulate_dataset": "dmpmanifold.tasks.throw.dataset",
    # analysis
    "analyze": "dmpmanifold.analysis.manifold",
    "ManifoldAnalysis": "dmpmanifold.analysis.manifold",
    "save_analysis": "dmpmanifold.analysis.output",
    # maps
    "KernelEstimator": "dmpmanifold.estimators.kernel",
    "DNNEstimator": "dmpmanifold.estimators.dnn",
    "GaussianProcessBaseline": "dmpmanifold.estimators.baselines",
    "KernelRidgeBaseline": "dmpmanifold.estimators.baselines",
    "KNNBaseline": "dmpmanifold.estimators.baselines",
    "LinearExtrapolationBaseline": "dmpmanifold.estimators.baselines",
    "TaskMetaMap": "dmpmanifold.tasks.throw.map",
    # run-time adaptation
    "Adapter": "dmpmanifold.tasks.throw.adaptation.adapter",
    "Plan": "dmpmanifold.tasks.throw.adaptation.adapter",
    "OutOfManifoldError": "dmpmanifold.errors",
    "UnreachableError": "dmpmanifold.errors",
    # the generic core (any task: spaces, the Task protocol, task files, map, adapter)
    "Parameter": "dmpmanifold.core.spaces",
    "ParameterSpace": "dmpmanifold.core.spaces",
    "Task": "dmpmanifold.core.task",
    "register_task": "dmpmanifold.core.task",
    "get_task": "dmpmanifold.core.task",
    "FileTask": "dmpmanifold.core.file_task",
    "TaskMap": "dmpmanifold.core.task_map",
    "TaskAdapter": "dmpmanifold.core.adapter",
    "Executor": "dmpmanifold.core.executor",
    "ForwardExecutor": "dmpmanifold.core.executor",
    "execute_table": "dmpmanifold.core.executor",
    "load_task": "dmpmanifold.core.file_task",
    # the built-in tasks as core Tasks, and the throw's executors
    "ThrowTask": "dmpmanifold.tasks.throw.task",
    "StrikeTask": "dmpmanifold.tasks.strike.task",
    "FlightExecutor": "dmpmanifold.tasks.throw.executors",
    "MujocoThrowCell": "dmpmanifold.tasks.throw.executors",
    "executor_for": "dmpmanifold.tasks.throw.executors",
    "GMRBaseline": "dmpmanifold.estimators.baselines",
    # the overhead camera
    "detect_ball": "dmpmanifold.tasks.throw.vision.detect",
    "load_image": "dmpmanifold.tasks.throw.vision.detect",
    "Calibration": "dmpmanifold.tasks.throw.vision.calibration",
    "DetectionError": "dmpmanifold.tasks.throw.vision.detect",
    "NoBallError": "dmpmanifold.tasks.throw.vision.detect",
    "MultipleBallsError": "dmpmanifold.tasks.throw.vision.detect",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


__all__ = ["__version__", *_EXPORTS]
