"""The arms of the plasticity study (:mod:`.warm_start`), apart from it so that the
command line can list them without importing torch."""

from typing import Any

# arm name -> what it changes in the base's TrainConfig (besides epochs, lr and the warm start)
ARM_SETTINGS: dict[str, dict[str, Any]] = {
    "delta_only": {"variant": "delta_only"},
    "full": {"variant": "full"},
    "full_gentle": {"variant": "full", "plastic_lr_scale": 0.1},
}
ARMS = tuple(ARM_SETTINGS)
