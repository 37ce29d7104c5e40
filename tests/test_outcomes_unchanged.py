"""The five experiments' outcomes, pinned to the last digit: a refactor must not change them.

Runs every experiment on the virtual hand and compares its outcome, field by field and
exactly, with the values measured with the law's extensions on (the same as
``python examples/<name>.py --json`` prints, wall time and file paths left out). A
difference means the physics, the controller or the scripts changed: if that was the
intent, rerun the examples with ``--json`` and paste the new values here.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from experiments.outcome import Outcome

#: What each run reports besides its wall time and the paths of its log and plot.
PINNED: dict[str, dict[str, Any]] = {   'pick_and_place': {   'experiment': 'pick_and_place',
                          'object': 'bottle',
                          'grasp_type': 'tripod',
                          'controller': 'synergy',
                          'lifted': True,
                          'lift_mm': 92.08411491591839,
                          'slip_mm': 0.05508703263237801,
                          'dropped': False,
                          'peak_normal_n': 10.703453587775119,
                          'mean_normal_n': 4.943243335996501,
                          'released': True,
                          'release_delay_s': 0.33999999999981156,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 25.99999999999647,
                          'friction': 0.5,
                          'mass_kg': 0.38,
                          'details': {'support_felt': 1.0, 'unanswered_frames': 0.0},
                          'error': '',
                          'held': True,
                          'success': True},
    'rotate_and_place': {   'experiment': 'rotate_and_place',
                            'object': 'chips_can',
                            'grasp_type': 'tripod',
                            'controller': 'synergy',
                            'lifted': True,
                            'lift_mm': 98.47185581526821,
                            'slip_mm': 3.2667781388408272,
                            'dropped': False,
                            'peak_normal_n': 5.240486894129643,
                            'mean_normal_n': 2.143434196946456,
                            'released': True,
                            'release_delay_s': 0.29999999999983373,
                            'early_release': False,
                            'crushed': False,
                            'sim_s': 32.499999999993754,
                            'friction': 0.5,
                            'mass_kg': 0.205,
                            'details': {'support_felt': 1.0, 'unanswered_frames': 0.0},
                            'error': '',
                            'held': True,
                            'success': True},
    'handover': {   'experiment': 'handover',
                    'object': 'chips_can',
                    'grasp_type': 'tripod',
                    'controller': 'synergy',
                    'lifted': True,
                    'lift_mm': 99.39229496580276,
                    'slip_mm': 0.29743105205204146,
                    'dropped': False,
                    'peak_normal_n': 4.9349846970560325,
                    'mean_normal_n': 2.947523181856155,
                    'released': True,
                    'release_delay_s': 0.09999999999994458,
                    'early_release': False,
                    'crushed': False,
                    'sim_s': 30.719999999993853,
                    'friction': 0.5,
                    'mass_kg': 0.205,
                    'details': {'unanswered_frames': 0.0},
                    'error': '',
                    'held': True,
                    'success': True},
    'pinch_handover': {   'experiment': 'pinch_handover',
                          'object': 'foam_brick',
                          'grasp_type': 'pinch',
                          'controller': 'synergy',
                          'lifted': True,
                          'lift_mm': 100.03067764155013,
                          'slip_mm': 0.2847919648512402,
                          'dropped': False,
                          'peak_normal_n': 2.77470882154688,
                          'mean_normal_n': 0.6696906588173467,
                          'released': True,
                          'release_delay_s': 0.09999999999994458,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 23.5999999999978,
                          'friction': 1.0,
                          'mass_kg': 0.028,
                          'details': {'unanswered_frames': 0.0},
                          'error': '',
                          'held': True,
                          'success': True},
    'add_weight': {   'experiment': 'add_weight',
                      'object': 'plastic_cup',
                      'grasp_type': 'tripod',
                      'controller': 'synergy',
                      'lifted': True,
                      'lift_mm': 50.03990075856144,
                      'slip_mm': 0.0,
                      'dropped': False,
                      'peak_normal_n': 2.0193096573872893,
                      'mean_normal_n': 0.7909829106585755,
                      'released': True,
                      'release_delay_s': 0.09999999999994458,
                      'early_release': False,
                      'crushed': False,
                      'sim_s': 24.51999999999729,
                      'friction': 0.4,
                      'mass_kg': 0.01,
                      'details': {   'size_before_step1_mm': 79.32060483588036,
                                     'size_after_step1_mm': 78.66763086628005,
                                     'size_before_step2_mm': 78.66763086628005,
                                     'size_after_step2_mm': 78.13922126018282,
                                     'size_before_step3_mm': 78.13922126018282,
                                     'size_after_step3_mm': 77.60673772798916,
                                     'mass_steps': 3,
                                     'tightened_steps': 3,
                                     'unanswered_frames': 0.0},
                      'error': '',
                      'held': True,
                      'success': True}}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PINNED))
def test_the_outcome_is_the_one_measured_before(
    name: str, experiment_outcomes: dict[str, Outcome]
) -> None:
    measured = json.loads(experiment_outcomes[name].to_json())
    for key in ("wall_s", "log", "plot"):
        measured.pop(key)
    changed = {key: (PINNED[name].get(key), measured.get(key))
               for key in PINNED[name].keys() | measured.keys()
               if PINNED[name].get(key) != measured.get(key)}
    assert not changed, f"{name}: (pinned, measured) differ: {changed}"
