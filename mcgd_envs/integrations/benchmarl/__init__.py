"""The suite's environments as a BenchMARL task family.

BenchMARL's own calls take them as they take its built-in tasks:

>>> from benchmarl.algorithms import IddpgConfig
>>> from benchmarl.experiment import Experiment, ExperimentConfig
>>> from benchmarl.models.mlp import MlpConfig
>>> from mcgd_envs.integrations.benchmarl import McgdTask
>>> experiment = Experiment(
...     task=McgdTask.SPREAD.get_from_yaml(),
...     algorithm_config=IddpgConfig.get_from_yaml(),
...     model_config=MlpConfig.get_from_yaml(),
...     critic_model_config=MlpConfig.get_from_yaml(),
...     seed=0,
...     config=ExperimentConfig.get_from_yaml(),
... )
>>> experiment.run()

``McgdTask`` has one member per base id (``SPREAD``, ``TAG``, ``WORLD``, ``HALFCHEETAH_2X3``,
``ANT_2X4``, ``ANT_4X2``); ``McgdTask.SPREAD.get_task({"shift": "dropout"})`` trains in the
world of ``mcgd/Spread-Dropout-v0`` (:class:`McgdTaskConfig` lists what a config sets).
"""

from mcgd_envs.package_version import install_line

try:
    import benchmarl  # noqa: F401
except ImportError as error:
    raise ImportError(
        f"mcgd_envs.integrations.benchmarl needs BenchMARL: {install_line('benchmarl')}"
    ) from error

from mcgd_envs.integrations.benchmarl.config import McgdTaskConfig
from mcgd_envs.integrations.benchmarl.task import McgdTask, McgdTaskClass

__all__ = ["McgdTask", "McgdTaskClass", "McgdTaskConfig"]
