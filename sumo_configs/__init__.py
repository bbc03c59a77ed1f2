"""The bundled SUMO scenarios, one folder each; installed as ``bas_acc.sumo_configs``.

Each folder holds the SUMO inputs (``<name>.sumocfg``, ``.net.xml``, ``.rou.xml``), the
plain-XML sources of the network, the script that regenerates it, and (for ``bas-acc run
--scenario <name>``) a ``scenario.toml``. ``pyproject.toml`` maps this folder into the package
at build time, so the wheel ships it; :func:`bas_acc.cosim.scenarios.scenario_dir` finds it.
"""
