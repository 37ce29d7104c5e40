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
                          'lift_mm': 91.75987016527765,
                          'slip_mm': 0.055704994780728136,
                          'dropped': False,
                          'peak_normal_n': 7.6024641578211645,
                          'mean_normal_n': 3.1017049596835946,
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
                            'lift_mm': 98.35749530784005,
                            'slip_mm': 3.3758741105454764,
                            'dropped': False,
                            'peak_normal_n': 4.582360534944636,
                            'mean_normal_n': 1.9301545909842932,
                            'released': True,
                            'release_delay_s': 0.17999999999990024,
                            'early_release': False,
                            'crushed': False,
                            'sim_s': 36.89999999999913,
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
                    'lift_mm': 99.36333173888335,
                    'slip_mm': 0.30537685795851177,
                    'dropped': False,
                    'peak_normal_n': 4.684672276700111,
                    'mean_normal_n': 2.7122941205440356,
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
                          'lift_mm': 100.1174970442544,
                          'slip_mm': 0.287711891006538,
                          'dropped': False,
                          'peak_normal_n': 3.016722162219355,
                          'mean_normal_n': 0.7715486881935661,
                          'released': True,
                          'release_delay_s': 0.09999999999994458,
                          'early_release': False,
                          'crushed': False,
                          'sim_s': 31.11999999999363,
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
                      'peak_normal_n': 1.7773965678200643,
                      'mean_normal_n': 0.5025164626573361,
                      'released': True,
                      'release_delay_s': 0.09999999999994458,
                      'early_release': False,
                      'crushed': False,
                      'sim_s': 32.499999999993754,
                      'friction': 0.4,
                      'mass_kg': 0.01,
                      'details': {   'size_before_step1_mm': 80.41083432056217,
                                     'size_after_step1_mm': 79.59230427562959,
                                     'size_before_step2_mm': 79.59230427562959,
                                     'size_after_step2_mm': 78.69723255623016,
                                     'size_before_step3_mm': 78.69723255623016,
                                     'size_after_step3_mm': 78.09037541337302,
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
