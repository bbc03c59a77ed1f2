"""bas_acc: adaptive cruise control co-simulation with barrier-state controllers.

The package root stays thin: ``import bas_acc`` loads no simulator, no plotting
library and no command-line framework. Import the subpackages you need
(``bas_acc.core``, ``bas_acc.controllers``, ``bas_acc.cosim``, ``bas_acc.log``).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
