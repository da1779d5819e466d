"""cpsim: control policies learned by imitation, on a simulated 30-DOF humanoid.

The public API re-exported here is the contract; everything else may change.
"""

from cpsim._version import __version__
from cpsim.errors import CpsimError, InputError, ModelError, PolicyFileError, ScenarioError

__all__ = [
    "__version__",
    "CpsimError",
    "InputError",
    "ModelError",
    "PolicyFileError",
    "ScenarioError",
]
