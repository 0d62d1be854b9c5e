"""Discrete dynamic movement primitives: canonical and transformation systems, fits."""

from hdmpjax.dmp.canonical import alpha_for_final_phase, phase
from hdmpjax.dmp.fit import (
    RBFDMP,
    DMPTask,
    fit_rbf,
    fit_rbf_batch,
    forcing_target,
    phases,
    reproduction_rmse,
    rmse,
    rollout_task,
    task_from_positions,
)
from hdmpjax.dmp.quaternion import QuatDMP, fit_quaternion_dmp
from hdmpjax.dmp.transformation import (
    FORMULATIONS,
    INTEGRATORS,
    DMPState,
    DMPSystem,
    rk4_step,
    rollout,
    step,
)

__all__ = [
    "FORMULATIONS",
    "INTEGRATORS",
    "DMPState",
    "DMPSystem",
    "DMPTask",
    "QuatDMP",
    "RBFDMP",
    "alpha_for_final_phase",
    "fit_rbf",
    "fit_quaternion_dmp",
    "fit_rbf_batch",
    "forcing_target",
    "phase",
    "phases",
    "reproduction_rmse",
    "rk4_step",
    "rmse",
    "rollout",
    "rollout_task",
    "step",
    "task_from_positions",
]
