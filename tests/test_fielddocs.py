"""A parameter set's Parameters section from its fields' ``#:`` comments."""

from __future__ import annotations

from dataclasses import dataclass

from pamsim.fielddocs import documented_fields, field_comments
from pamsim.plant import PlantParams


def test_a_parameter_set_is_documented_from_its_field_comments():
    comments = field_comments(PlantParams)
    assert "pulley_radius_m" in comments and "[m]" in comments["pulley_radius_m"][1]
    assert "pulley_radius_m : float" in PlantParams.__doc__
    assert all(text for _, text in comments.values())  # every field has its comment


def test_comments_above_and_beside_a_field_are_read():
    @documented_fields
    @dataclass
    class Two:
        """Two numbers."""

        #: The first [s]: chosen.
        a: float = 1.0
        b: int = 2  #: the second [-]

    assert field_comments(Two) == {"a": ("float", "The first [s]: chosen."),
                                   "b": ("int", "the second [-]")}
    assert "a : float" in Two.__doc__ and "b : int" in Two.__doc__
