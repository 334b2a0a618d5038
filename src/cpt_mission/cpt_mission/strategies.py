"""The strategies: which layers each runs, by layer name. Names only, so the params schema (which
checks ``strategy``) and the layer registry (which builds the layers) both read it from below.
Installed strategy plugins (entry-point group ``cpt.strategies``, ``cpt_mission.plugins``) follow
cpt's own; ``cpt_mission.layers`` checks that every strategy's layers exist."""

from __future__ import annotations

from cpt_mission.plugins import PluginError, strategy_plugins

__all__ = ["BUILTIN", "STRATEGIES"]

#: strategy name (scenario key ``strategy``) -> the layers it runs; ``paper`` is the paper's stack.
#: Surge-cast and surge-spiral emit LCDPs, so the paper's Declare-Source layer (``declare.method``)
#: declares for them; infotaxis and the particle filter declare by their own rule and go home
#: themselves. Avoid-Obstacle (with obstacles) and the geofence (on a vehicle) are in every strategy.
STRATEGIES: dict[str, tuple[str, ...]] = {
    "paper": ("find_plume", "maintain_plume", "reacquire_plume", "plume_map", "declare_source", "avoid_obstacle",
              "geofence"),
    "surge_cast": ("find_plume", "surge_cast", "declare_source", "avoid_obstacle", "geofence"),
    "surge_spiral": ("find_plume", "surge_spiral", "declare_source", "avoid_obstacle", "geofence"),
    "infotaxis": ("infotaxis", "avoid_obstacle", "geofence"),
    "particle_filter": ("find_plume", "particle_filter", "avoid_obstacle", "geofence"),
}

#: cpt's own strategies (a plugin may not reuse their names)
BUILTIN = frozenset(STRATEGIES)
for _name, _layers, _dist in strategy_plugins():
    if _name in BUILTIN:
        raise PluginError(f"plugin strategy {_name!r} (cpt.strategies, distribution {_dist}) clashes with cpt's "
                          f"built-in strategy {_name!r}; rename its entry point")
    STRATEGIES[_name] = _layers
