"""The objective's bands (quatgrasp.sim.objective): ordered by status, monotone in epsilon, decodable."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from quatgrasp.sim.objective import (COLLISION_OBJECTIVE, DISTURBED_SUCCESS_OBJECTIVE, DROPPED_OBJECTIVE,
                                     MISSED_OBJECTIVE, NOT_LOCAL_SUCCESS_OBJECTIVE, RIM_GRASP_OBJECTIVE,
                                     SIMULATION_FAILURE_OBJECTIVE, SLIPPED_OBJECTIVE, is_rim_grasp, objective_for)

EPSILONS = st.floats(-0.3, 0.3, allow_nan=False)
LENGTHS = st.floats(0.0, 0.02, allow_nan=False)

# (status, rim_local, disturbed) from the best band to the worst, with each band's lower and upper edge
BANDS = [
    (("success", True, False), RIM_GRASP_OBJECTIVE, RIM_GRASP_OBJECTIVE + 1),
    (("success", False, False), NOT_LOCAL_SUCCESS_OBJECTIVE, RIM_GRASP_OBJECTIVE),
    (("success", True, True), DISTURBED_SUCCESS_OBJECTIVE, NOT_LOCAL_SUCCESS_OBJECTIVE),
    (("object_slipped", True, False), SLIPPED_OBJECTIVE, DISTURBED_SUCCESS_OBJECTIVE),
    (("object_dropped", True, False), DROPPED_OBJECTIVE, SLIPPED_OBJECTIVE),
    (("object_missed", True, False), MISSED_OBJECTIVE - 1, MISSED_OBJECTIVE),
    (("collision_initially", True, False), COLLISION_OBJECTIVE - 1, COLLISION_OBJECTIVE),
]


@given(EPSILONS, LENGTHS, LENGTHS)
def test_each_status_stays_in_its_band_and_only_the_top_band_is_a_rim_grasp(eps, penetration, distance):
    for (status, local, disturbed), low, high in BANDS:
        value = objective_for(status, eps, local, penetration, distance, disturbed)
        assert low <= value <= high
        assert bool(is_rim_grasp(value)) == (status == "success" and local and not disturbed)
    failure = objective_for("simulation_failure", eps, True, penetration, distance)
    assert failure == SIMULATION_FAILURE_OBJECTIVE < COLLISION_OBJECTIVE - 1


@given(EPSILONS, EPSILONS)
def test_holding_bands_rise_with_epsilon(low, high):
    low, high = min(low, high), max(low, high)
    for (status, local, disturbed), _, _ in BANDS[:5]:
        assert objective_for(status, low, local, 0.0, 0.0, disturbed) <= objective_for(status, high, local, 0.0,
                                                                                        0.0, disturbed)
