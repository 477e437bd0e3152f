"""Sensor slots and layouts (paper §3; docs/design.md "Angles")."""

from __future__ import annotations

import pytest

from mkalpha_mj.world.layout import PAPER_GENOME, SensorLayout, n_slots, parse_layout, slot_angle_deg


def test_slot_count_is_floor_pi_d_over_l() -> None:
    """floor(pi * 10 cm / 2 cm) = 15 slots; other sizes follow the same formula."""
    assert n_slots() == 15
    assert n_slots(0.10, 0.02) == 15
    assert n_slots(0.20, 0.02) == 31
    assert n_slots(0.05, 0.05) == 3


def test_paper_genome_gives_the_papers_angles() -> None:
    """101000010000010 is slots 0, 2, 7, 13 = 0, 48, 168, 312 degrees (§3)."""
    lay = SensorLayout.from_genome(PAPER_GENOME)
    assert lay.slots == (0, 2, 7, 13)
    assert lay.angles_deg == (0.0, 48.0, 168.0, 312.0)
    assert lay.genome == PAPER_GENOME and lay.spec == PAPER_GENOME
    assert slot_angle_deg(1, 15) == 24.0


def test_genome_as_list_equals_genome_as_string() -> None:
    """A list of 0/1 genes is the same layout as its string."""
    bits = [int(c) for c in PAPER_GENOME]
    assert SensorLayout.from_genome(bits) == SensorLayout.from_genome(PAPER_GENOME)


def test_uniform_layout_and_its_text_form() -> None:
    """The hand-designed layout is 0/90/180/270 and round-trips through 'uniform'."""
    lay = SensorLayout.uniform()
    assert lay.angles_deg == (0.0, 90.0, 180.0, 270.0)
    assert lay.genome is None and lay.spec == "uniform"
    assert parse_layout("uniform") == lay


def test_arbitrary_angles_are_sorted_and_normalised() -> None:
    """Angles are taken modulo 360 and sorted: the one sensor order is ascending angle."""
    lay = SensorLayout.from_angles([270, -90.5, 10, 400])
    assert lay.angles_deg == (10.0, 40.0, 269.5, 270.0)
    assert parse_layout(lay.spec) == lay


@pytest.mark.parametrize(
    ("genome", "match"),
    [
        ("10100001000001", "14 genes, expected 15"),
        ("1010000100000100", "16 genes"),
        ("10100001000001x", "other than 0/1"),
        ("000000000000000", "no sensor"),
        ("111110000000000", "5 sensors, more than max_sensors=4"),
        ([1, 0, 2] + [0] * 12, "gene other than 0/1"),
    ],
)
def test_bad_genomes_name_the_value(genome: object, match: str) -> None:
    """Wrong length, a bad character, no sensor or too many sensors: ValueError naming it."""
    with pytest.raises(ValueError, match=match):
        SensorLayout.from_genome(genome)  # type: ignore[arg-type]


def test_bad_angles_are_rejected() -> None:
    """Duplicates, non-finite angles and too many sensors are errors."""
    with pytest.raises(ValueError, match="share one angle"):
        SensorLayout.from_angles([0, 360])
    with pytest.raises(ValueError, match="finite"):
        SensorLayout.from_angles([float("nan")])
    with pytest.raises(ValueError, match="more than max_sensors"):
        SensorLayout.from_angles([0, 1, 2, 3, 4])
    with pytest.raises(ValueError, match="numbers"):
        parse_layout("angles:0,x")
