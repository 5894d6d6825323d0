"""The field table of a finger report and the three forms made from it."""

from __future__ import annotations

import math

from grasp_state_monitor.supervision.fields import (
    DIAGNOSTIC_KEYS,
    GRASP_STATE_FIELDS,
    GRASP_STATE_LABEL,
    GRASP_STATE_SIZE,
    grasp_state_vector,
    parse_timeline_cell,
    REPORT_FIELDS,
    report_key_values,
    TIMELINE_COLUMNS,
    timeline_row,
    timeline_value,
)
from grasp_state_monitor.supervision.level import Level
from grasp_state_monitor.supervision.report import FingerReport, make_report
import pytest


def sample_report() -> FingerReport:
    return make_report(
        finger='left', level=Level.WARN, outcome='STABLE_EQUILIBRIUM', outcome_code=1,
        message='object slides', now_s=12.5, stamp_s=12.25, k2_over_l2=0.5, theta2=0.75,
        f1=-0.125, f2=0.25, time_to_event=1.5, final_k2_over_l2=0.375, final_theta2=0.5,
        travel=0.3, theta1_rate=0.2, proximal_contact=False, distal_contact=True,
        actuator_torque=0.1, recommended_actuator_torque=0.2, near_frontier=True,
        contact_shape='point', plane='80 x 80 cells, point', recommendation='raise Ta')


def test_published_names_and_orders_stay_as_documented() -> None:
    assert GRASP_STATE_LABEL == ('k2_over_l2,theta2,f1,f2,time_to_event,final_k2_over_l2,'
                                 'final_theta2,proximal_contact,distal_contact,outcome_code')
    assert GRASP_STATE_SIZE == len(GRASP_STATE_FIELDS) == 10
    assert TIMELINE_COLUMNS == (
        'stamp_s', 'finger', 'level', 'outcome', 'k2_over_l2', 'theta2_rad', 'f1_N', 'f2_N',
        'proximal_contact', 'distal_contact', 'final_k2_over_l2', 'final_theta2_rad',
        'time_to_event_s', 'recommended_actuator_torque_Nm',
        'recommended_spring_stiffness_Nm_per_rad', 'message', 'proximal_contact_age_s',
        'distal_contact_age_s', 'loss_probability', 'theta1_rad', 'actuator_effort_Nm',
        'theta1_sigma_rad', 'theta2_sigma_rad', 'k2_sigma_m', 'observer_residual',
        'estimate_mode')
    assert [k for k, _ in report_key_values(sample_report())] == [
        'outcome', 'k2_over_l2', 'theta2 (rad)', 'f1 (N)', 'f2 (N)', 'time_to_event (s)',
        'final_k2_over_l2', 'final_theta2 (rad)', 'travel (rad)', 'theta1_rate (rad/s)',
        'contacts', 'proximal_contact_age (s)', 'distal_contact_age (s)',
        'actuator_torque (N m)', 'actuator_torque_source',
        'recommended_actuator_torque (N m)', 'recommended_spring_stiffness (N m/rad)',
        'recommendation', 'near_frontier', 'loss_probability', 'contact_shape', 'plane',
        'input_problems', 'stamp (s)', 'low_margin_actuator_torque (N m)', 'theta1 (rad)',
        'theta1_sigma (rad)', 'theta2_sigma (rad)', 'k2_sigma (m)', 'observer_residual',
        'estimate_mode', 'proximal_contact_source']


def test_every_form_comes_from_the_table() -> None:
    attrs = {f.attr for f in REPORT_FIELDS}
    assert set(GRASP_STATE_FIELDS) <= attrs
    assert set(TIMELINE_COLUMNS) == {f.column for f in REPORT_FIELDS if f.column}
    assert {f.attr: f.key for f in REPORT_FIELDS if f.key} == DIAGNOSTIC_KEYS
    assert DIAGNOSTIC_KEYS['theta2'] == 'theta2 (rad)'
    assert DIAGNOSTIC_KEYS['stamp_s'] == 'stamp (s)'
    for f in REPORT_FIELDS:
        assert hasattr(sample_report(), f.attr), f.attr


def test_key_values_are_formatted_by_kind() -> None:
    values = dict(report_key_values(sample_report()))
    assert values['theta2 (rad)'] == '0.75'
    assert values['f1 (N)'] == '-0.125'
    assert values['final_theta2 (rad)'] == '0.5'
    assert values['recommended_spring_stiffness (N m/rad)'] == 'nan'
    assert values['contacts'] == 'distal'
    assert values['near_frontier'] == 'true'
    assert values['stamp (s)'] == '12.250'
    assert values['recommendation'] == 'raise Ta'


def test_grasp_state_vector_and_timeline_row() -> None:
    r = sample_report()
    assert grasp_state_vector(r) == [0.5, 0.75, -0.125, 0.25, 1.5, 0.375, 0.5, 0.0, 1.0, 1.0]
    row = timeline_row(r)
    assert len(row) == len(TIMELINE_COLUMNS)
    assert row[:10] == (12.5, 'left', 'WARN', 'STABLE_EQUILIBRIUM', 0.5, 0.75, -0.125, 0.25,
                        0, 1)
    assert row[10:14] == (0.375, 0.5, 1.5, 0.2)
    assert math.isnan(row[14]) and row[15] == 'object slides'
    assert type(row[8]) is int


def test_rows_are_read_by_column_name() -> None:
    row = timeline_row(sample_report())
    assert timeline_value(row, 'theta2_rad') == 0.75
    assert timeline_value(row, 'stamp_s') == 12.5
    as_read = dict(zip(TIMELINE_COLUMNS, row, strict=True))
    assert timeline_value(as_read, 'finger') == 'left'
    with pytest.raises(KeyError):
        timeline_value(row, 'theta2 (rad)')


def test_cells_are_parsed_by_column_kind() -> None:
    assert parse_timeline_cell('theta2_rad', '0.75') == 0.75
    assert math.isnan(parse_timeline_cell('f1_N', 'nan'))
    assert parse_timeline_cell('time_to_event_s', 'inf') == math.inf
    assert parse_timeline_cell('distal_contact', '1') is True
    assert parse_timeline_cell('proximal_contact', '0') is False
    assert parse_timeline_cell('level', 'WARN') == 'WARN'
    assert parse_timeline_cell('message', 'object slides') == 'object slides'
    assert parse_timeline_cell('extra_column', '2.5') == 2.5
