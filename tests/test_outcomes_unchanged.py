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
                          'lift_mm': 92.24338811170787,
                          'slip_mm': 0.05585220040909397,
                          'dropped': False,
                          'peak_normal_n': 10.019087318883509,
                          'mean_normal_n': 4.592710944217663,
                          'released': True,
                          'release_delay_s': 0.43999999999975614,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 33.19999999999461,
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
                            'lift_mm': 98.91821244735604,
                            'slip_mm': 2.9091696095242403,
                            'dropped': False,
                            'peak_normal_n': 5.820884715583229,
                            'mean_normal_n': 3.0205293123003583,
                            'released': True,
                            'release_delay_s': 0.3999999999997783,
                            'early_release': False,
                            'crushed': False,
                            'sim_s': 32.639999999993925,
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
                    'lift_mm': 99.4439857389955,
                    'slip_mm': 0.2929830130485552,
                    'dropped': False,
                    'peak_normal_n': 4.908249297556364,
                    'mean_normal_n': 2.96150445774396,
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
                          'lift_mm': 100.0189886012213,
                          'slip_mm': 0.2854411919028826,
                          'dropped': False,
                          'peak_normal_n': 2.6964994298424627,
                          'mean_normal_n': 0.7114578982189016,
                          'released': True,
                          'release_delay_s': 0.09999999999994458,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 23.57999999999781,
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
                      'lift_mm': 49.9890528579883,
                      'slip_mm': 0.0,
                      'dropped': False,
                      'peak_normal_n': 2.011708223350381,
                      'mean_normal_n': 0.7472117434735503,
                      'released': True,
                      'release_delay_s': 0.09999999999994458,
                      'early_release': False,
                      'crushed': False,
                      'sim_s': 24.51999999999729,
                      'friction': 0.4,
                      'mass_kg': 0.01,
                      'details': {   'size_before_step1_mm': 79.56979263415609,
                                     'size_after_step1_mm': 78.71797609398692,
                                     'size_before_step2_mm': 78.71797609398692,
                                     'size_after_step2_mm': 78.17240185017772,
                                     'size_before_step3_mm': 78.17240185017772,
                                     'size_after_step3_mm': 77.66216056593898,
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
