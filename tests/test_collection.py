"""How the suite is collected for ``make test``'s two workers (tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

from conftest import LONGEST_FIRST, longest_first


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
