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
                          'lift_mm': 92.04249196770925,
                          'slip_mm': 0.055566552969964565,
                          'dropped': False,
                          'peak_normal_n': 8.523931615992907,
                          'mean_normal_n': 3.562879817689408,
                          'released': True,
                          'release_delay_s': 0.07999999999995566,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 37.319999999999645,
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
                            'lift_mm': 98.77709397666212,
                            'slip_mm': 3.0623364819607453,
                            'dropped': False,
                            'peak_normal_n': 6.907892314909525,
                            'mean_normal_n': 2.759692923061183,
                            'released': True,
                            'release_delay_s': 0.15999999999991132,
                            'early_release': False,
                            'crushed': False,
                            'sim_s': 36.87999999999911,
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
                    'lift_mm': 99.15485829345543,
                    'slip_mm': 0.2156696154130057,
                    'dropped': False,
                    'peak_normal_n': 3.8920177354991212,
                    'mean_normal_n': 2.265850427547583,
                    'released': True,
                    'release_delay_s': 0.09999999999994458,
                    'early_release': False,
                    'crushed': False,
                    'sim_s': 35.77999999999776,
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
                          'lift_mm': 100.0643644142955,
                          'slip_mm': 0.2841499755852155,
                          'dropped': False,
                          'peak_normal_n': 3.0674130694116135,
                          'mean_normal_n': 0.6354602107593741,
                          'released': True,
                          'release_delay_s': 0.09999999999994458,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 31.13999999999362,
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
                      'lift_mm': 49.629418021271135,
                      'slip_mm': 0.0,
                      'dropped': False,
                      'peak_normal_n': 1.8558743321807838,
                      'mean_normal_n': 0.5291924847229228,
                      'released': True,
                      'release_delay_s': 0.09999999999994458,
                      'early_release': False,
                      'crushed': False,
                      'sim_s': 31.759999999993276,
                      'friction': 0.4,
                      'mass_kg': 0.01,
                      'details': {   'size_before_step1_mm': 80.41083432056217,
                                     'size_after_step1_mm': 79.57015094798717,
                                     'size_before_step2_mm': 79.57015094798717,
                                     'size_after_step2_mm': 78.35797343900376,
                                     'size_before_step3_mm': 78.35797343900376,
                                     'size_after_step3_mm': 77.962129573027,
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
