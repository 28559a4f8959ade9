"""Keywords renamed in the one entry-point convention: an old name is an error that names the new one."""

from __future__ import annotations

import functools
from typing import Callable, Mapping

from .errors import OptionTypeError

__all__ = ["renamed_keywords"]


def renamed_keywords(renames: Mapping[str, str]) -> Callable:
    """Decorator: calling with an old keyword (a key of ``renames``) raises :class:`OptionTypeError`.

    The message names the new keyword (``renames[old]``), so the caller knows what to write; the
    old name is never accepted silently.
    """

    def decorate(func: Callable) -> Callable:
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            for old, new in renames.items():
                if old in kwargs:
                    raise OptionTypeError(f"{func.__name__}() has no keyword {old!r}: it is called {new!r} "
                                          f"now (pass {new}=...).")
            return func(*args, **kwargs)

        return wrapper

    return decorate
