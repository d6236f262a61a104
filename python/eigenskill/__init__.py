"""eigenskill — learn a sensor-based manipulation skill without hand-eye calibration.

PCA of raw sensor patterns (hand-camera images, force/torque) and an adaptive B-spline fuzzy
controller that maps the principal components to the robot's motion correction — the system of
"Learning Manipulation Skills by Combining PCA Technique and Adaptive Interpolation".

    import eigenskill as es
    model = es.SkillModel.fit(images=frames, outputs=moves, output_names=["dx", "dy"], components=5)
    p = model.predict(frame)          # p.status, p.action, p.action_dict, p.residual
    model.save("skill.esk")

The simulated cell (MuJoCo, loaded on first use) reproduces the paper's experiments:

    cell = es.Cell("grasp")
    cell.collect("data")              # systematic perturbation around the goal (§4.2)
    model = es.SkillModel.fit("data")
    es.run_servo(model, cell)         # sense → predict → move until the correction is in tolerance
"""
from ._eigenskill import (  # noqa: F401
    BsplineController,
    collect,
    DatasetError,
    Eigenspace,
    Error,
    Frame,
    ImageError,
    ModelFileError,
    NumericalError,
    OptionError,
    Prediction,
    RobotProgram,
    SimError,
    SkillModel,
    __version__,
    has_sim,
    online_threads,
    option_table,
    run_servo,
    set_online_threads,
)

__all__ = [
    "BsplineController", "DatasetError", "Eigenspace", "Error", "Frame", "ImageError", "ModelFileError",
    "NumericalError", "OptionError", "Prediction", "SimError", "SkillModel", "online_threads", "option_table",
    "run_servo", "set_online_threads", "has_sim",
]
if has_sim:  # False in a build with -DEIGENSKILL_SIM=OFF: no simulated cell
    from ._eigenskill import Cell  # noqa: F401

    __all__.append("Cell")
