"""A read-only mapping that survives pickling (for values a check has vouched for)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any


class FrozenMapping(Mapping):
    """A dict that cannot be changed after it is made.

    A checked configuration (a task's meta box, say) must not be widened by assigning into it
    later: the check would then vouch for something it never saw. ``types.MappingProxyType``
    would do, but it cannot be pickled, and configurations travel to worker processes
    (``--scheduler``, joblib). Equal to a dict with the same items; hashable when its values are.

    Parameters
    ----------
    items : mapping
        Copied; later changes to it do not show here.
    """

    __slots__ = ("_d",)

    def __init__(self, items: Mapping[str, Any] = ()) -> None:
        object.__setattr__(self, "_d", dict(items))

    def __getitem__(self, key: str) -> Any:
        return self._d[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __hash__(self) -> int:
        return hash(tuple(self._d.items()))

    def __repr__(self) -> str:
        return repr(self._d)

    def __reduce__(self) -> tuple:
        return (type(self), (self._d,))
