"""One travel-cost protocol with one name, and its implementations in a production module."""

from __future__ import annotations

import pytest

import grammps.mission.reference as reference
import grammps.planner as planner
import grammps.planner.costs as planner_costs
from grammps.mission import costs as mission_costs
from grammps.mission.metric import TravelCosts


def test_the_planner_exports_the_mission_protocol_under_its_own_name() -> None:
    assert planner.TravelCosts is TravelCosts
    assert "TravelCosts" in planner.__all__
    assert "CostProvider" not in planner.__all__
    assert "CostProvider" not in planner_costs.__all__


def test_providers_live_in_a_production_module_and_the_oracle_imports_them() -> None:
    for cls in (mission_costs.TableCosts, mission_costs.EuclideanCosts):
        assert cls.__module__ == "grammps.mission.costs"
        assert isinstance(cls({}, {}), TravelCosts)
    # the oracle and the planner use the very same classes (one release of old import paths)
    assert reference.TableCosts is mission_costs.TableCosts
    assert "TableCosts" not in reference.__all__
    assert planner.TableCosts is mission_costs.TableCosts
    assert planner.EuclideanCosts is mission_costs.EuclideanCosts
    assert planner_costs.EuclideanCosts is mission_costs.EuclideanCosts


def test_the_old_alias_still_names_the_same_protocol_and_warns() -> None:
    with pytest.warns(DeprecationWarning, match="TravelCosts"):
        assert planner_costs.CostProvider is TravelCosts
    with pytest.warns(DeprecationWarning, match="TravelCosts"):
        assert planner.CostProvider is TravelCosts
