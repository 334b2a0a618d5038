"""A small seeded Monte Carlo on the built-in `obstacles` scenario (issue 8): Avoid-Obstacle keeps the
vehicle off every rock (zero collisions), missions still succeed, and the layer only takes over
near obstacles (it is not active most of the time). The full target is
``cpt montecarlo --scenario obstacles --runs 1000 --seed 2026``: success >= 95 %, collisions = 0."""

from cpt_experiments.montecarlo import mission_seeds
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario

RUNS = 16


def test_obstacles_monte_carlo_zero_collisions_and_success():
    scenario = load_scenario("obstacles")
    outcomes, collisions, active = [], 0, []
    for seed in mission_seeds(2026, RUNS):
        m = Mission(scenario, seed, trace=True)
        r = m.run()
        outcomes.append(r["outcome"])
        collisions += r["collisions"]
        active.append(sum(a == "avoid_obstacle" for a in m.trace.active) / len(m.trace.active))
    assert collisions == 0
    assert outcomes.count("success") >= RUNS - 2, outcomes
    assert sum(active) / RUNS < 0.3, active  # it steers around obstacles, it does not run the mission
