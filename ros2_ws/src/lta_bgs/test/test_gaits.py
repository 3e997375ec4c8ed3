"""The gait table: ids, names, values (DESIGN section 7) and parsing."""

import re
from pathlib import Path

import numpy as np
import pytest

from lta_bgs import gaits

GAIT_COMMAND_MSG = Path(__file__).resolve().parents[2] / "lta_msgs" / "msg" / "GaitCommand.msg"


def test_ids_match_the_gait_command_message_constants():
    text = GAIT_COMMAND_MSG.read_text()
    for gait_id, name in enumerate(gaits.NAMES):
        match = re.search(rf"^uint8 {name.upper()}=(\d+)", text, flags=re.MULTILINE)
        assert match, f"{name.upper()} missing from {GAIT_COMMAND_MSG}"
        assert int(match.group(1)) == gait_id == getattr(gaits, name.upper())
    assert re.search(rf"^uint8 AUTO={gaits.AUTO}\b", text, flags=re.MULTILINE)


def test_table_is_the_authors_code_table():
    expected = {
        "stand": (1.0, 1.0, (0, 0, 0, 0)),
        "trot": (0.4, 0.5, (0, 0.5, 0.5, 0)),
        "run": (0.3, 0.4, (0, 0.5, 0.5, 0)),
        "bound": (0.4, 0.4, (0.5, 0.5, 0, 0)),
        "pronk": (0.5, 0.5, (0, 0, 0, 0)),
        "limp": (0.4, 0.5, (0.5, 0.5, 0.5, 0)),
        "amble": (0.5, 0.625, (0, 0.5, 0.25, 0.75)),
        "hop": (0.3, 0.5, (0, 0, 0, 0)),
    }
    assert gaits.NAMES == tuple(expected)
    for gait_id, (period, duty, offsets) in enumerate(expected.values()):
        assert gaits.PERIOD[gait_id] == period
        assert gaits.DUTY[gait_id] == duty
        np.testing.assert_array_equal(gaits.OFFSETS[gait_id], offsets)


def test_table_arrays_are_read_only():
    with pytest.raises(ValueError):
        gaits.PERIOD[0] = 2.0


def test_parse_gait():
    assert gaits.parse_gait("trot") == gaits.TROT
    assert gaits.parse_gait("  Amble ") == gaits.AMBLE
    assert gaits.parse_gait("unnatural") == gaits.LIMP      # Table S2's name for limp
    with pytest.raises(ValueError, match="unknown gait 'gallop'.*trot"):
        gaits.parse_gait("gallop")


def test_an_unknown_gait_name_lists_the_known_ones():
    with pytest.raises(ValueError) as error:
        gaits.parse_gait("gallop")
    assert str(error.value) == ("unknown gait 'gallop'; known gaits: "
                                "stand, trot, run, bound, pronk, limp, amble, hop")


def test_frozen_makes_read_only_float_arrays():
    # PERIOD, DUTY and OFFSETS are built with it at import; checked here on fresh values.
    array = gaits._frozen([[1, 2], [3, 4]])
    assert array.dtype == np.float64 and not array.flags.writeable
    np.testing.assert_array_equal(array, [[1.0, 2.0], [3.0, 4.0]])
    assert gaits.PERIOD.dtype == gaits.DUTY.dtype == gaits.OFFSETS.dtype == np.float64
