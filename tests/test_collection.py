"""How the suite is collected for ``make test``'s workers (tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

from conftest import LONGEST_FIRST, SPLIT, longest_first, work_unit


def test_every_longest_first_name_is_a_test_module():
    """A module renamed or removed drops out of the list loudly, not silently."""
    stems = {p.stem for p in Path(__file__).parent.glob("test_*.py")}
    assert set(LONGEST_FIRST) <= stems, set(LONGEST_FIRST) - stems


def test_the_longest_modules_come_first_in_their_order_and_each_keeps_its_own(request):
    """In this session's collection, and for a made-up list of items."""
    seen = list(dict.fromkeys(item.path.stem for item in request.session.items))
    ranked = [s for s in seen if s in LONGEST_FIRST]
    assert seen[:len(ranked)] == ranked
    assert ranked == [s for s in LONGEST_FIRST if s in ranked]

    class Item:
        def __init__(self, stem: str, name: str) -> None:
            self.path, self.name = Path(f"tests/{stem}.py"), name

    items = [Item("test_a", "1"), Item(LONGEST_FIRST[1], "1"), Item("test_a", "2"),
             Item(LONGEST_FIRST[0], "1"), Item(LONGEST_FIRST[1], "2")]
    longest_first(items)
    assert [(i.path.stem, i.name) for i in items] == [
        (LONGEST_FIRST[0], "1"), (LONGEST_FIRST[1], "1"), (LONGEST_FIRST[1], "2"),
        ("test_a", "1"), ("test_a", "2")]


def test_a_split_modules_tests_are_units_of_their_own_and_every_other_module_is_one():
    """Under ``make test`` (``--dist loadscope`` with conftest's scheduler) a module's
    fixtures are set up once, its network namespaces and ports never used twice at once; the
    split modules' tests spread over the workers."""
    stems = {p.stem for p in Path(__file__).parent.glob("test_*.py")}
    assert SPLIT <= stems, SPLIT - stems
    assert work_unit("tests/test_bag.py::test_a[x]") == "tests/test_bag.py"
    split = sorted(SPLIT)[0]
    assert work_unit(f"tests/{split}.py::test_a[x]") == f"tests/{split}.py::test_a[x]"


def test_make_test_schedules_with_that_scheduler(pytestconfig):
    """The scheduler conftest makes for ``--dist loadscope``: units as above, in collection
    order; none for other modes (xdist's own)."""
    import copy

    from conftest import pytest_xdist_make_scheduler

    config = copy.copy(pytestconfig)
    config.option = copy.copy(pytestconfig.option)
    config.option.dist, config.option.tx = "loadscope", ["2*popen"]
    config.option.loadscopereorder = True
    sched = pytest_xdist_make_scheduler(config, None)
    assert sched is not None and config.option.loadscopereorder is False
    assert sched._split_scope("tests/test_bag.py::test_a") == "tests/test_bag.py"
    config.option.dist = "loadfile"
    assert pytest_xdist_make_scheduler(config, None) is None
