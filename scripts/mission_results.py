"""Mission JSONs of fixed seeds (the before-file of the architecture change)."""
import json, sys
from cpt_bringup.core.scenario import load_scenario
from cpt_bringup.core.mission import run_mission
CASES = (("paper", [], range(1, 51)), ("obstacles", [], range(1, 11)), ("verify", [], range(1, 11)),
         ("paper", ["declare.method=refined", "behaviors.plume_map.enabled=true"], range(1, 11)))
out = {}
for name, sets, seeds in CASES:
    sc = load_scenario(name, sets)
    for s in seeds:
        r = run_mission(sc, s)
        r.pop("wall_s", None)
        out[f"{name}{'+' + '+'.join(sets) if sets else ''}/{s}"] = r
json.dump(out, open(sys.argv[1], "w"), indent=1, sort_keys=True)
