"""Whether a subclass redefines the maths a compiled path implements."""

from __future__ import annotations


def overrides(obj: object, cls: type, *names: str) -> bool:
    """Whether ``type(obj)`` redefines any of ``cls``'s methods ``names``.

    A compiled path (``kernel_spec``) knows the maths of ``cls`` only: a subclass that
    redefines it must run the NumPy path, which calls its methods.
    """
    return any(getattr(type(obj), n) is not getattr(cls, n) for n in names)
