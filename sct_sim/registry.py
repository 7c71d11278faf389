"""Named registries: the extension points' one table each (docs/design.md §2.4).

A registry maps the names a user types or a file stores (a pilot on the command line, a
transition's ``"type"`` in an SCT file) to what they stand for. Adding a behaviour is a class
and one :meth:`Registry.register` line; a name that is not registered is a one-line
:class:`~sct_sim.errors.InvalidInputError` listing the registered ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any, Generic, TypeVar

from sct_sim.errors import InvalidInputError, unknown_name

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind by name, in the order they were registered.

    Args:
        kind: What an entry is, for messages (``"pilot"``, ``"transition"``).
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}

    def register(self, name: str, entry: T) -> T:
        """Add ``entry`` under ``name`` and return it.

        Raises:
            InvalidInputError: ``name`` is empty or already taken (a second behaviour under
                one name would silently replace the first).
        """
        if not isinstance(name, str) or not name:
            raise InvalidInputError(f"a {self.kind} needs a non-empty name, got {name!r}")
        if name in self._entries:
            raise InvalidInputError(f"a {self.kind} named {name!r} is already registered")
        self._entries[name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove a registered entry (a plug-in withdrawn); unknown names are an error."""
        self[name]
        del self._entries[name]

    def __getitem__(self, name: object) -> T:
        """The entry named ``name``.

        Raises:
            InvalidInputError: ``unknown <kind> 'x'; known: a, b, c``, naming the closest
                one if one is close (:func:`~sct_sim.errors.unknown_name`).
        """
        if isinstance(name, str) and name in self._entries:
            return self._entries[name]
        raise unknown_name(self.kind, name, self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._entries)

    def entries(self) -> tuple[T, ...]:
        """The registered entries, in registration order."""
        return tuple(self._entries.values())


def from_tagged_dict(registry: Registry[type[T]], d: Any, where: str) -> T:
    """Build an entry from its file form ``{"type": name, parameter: value, ...}``.

    The registered classes are dataclasses: their fields are the parameters, all required;
    their own checks (``__post_init__``) run. Extra keys are ignored, as everywhere in the
    file formats.

    Raises:
        InvalidInputError: not an object, an unknown ``type``, a missing parameter, or a
            parameter the class refuses; each names the entry by ``where``.
    """
    if not isinstance(d, dict):
        raise InvalidInputError(f"{where}: expected an object, got {type(d).__name__}")
    try:
        cls = registry[d.get("type")]
    except InvalidInputError as exc:
        raise InvalidInputError(f"{where}.type: {exc}") from None
    params = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    missing = [p for p in params if p not in d]
    if missing:
        raise InvalidInputError(f"missing entry '{where}.{missing[0]}'")
    try:
        return cls(**{p: d[p] for p in params})
    except InvalidInputError as exc:
        raise InvalidInputError(f"{where}: {exc}") from None
