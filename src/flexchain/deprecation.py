"""Deprecated call forms kept working for one release, with a :class:`DeprecationWarning`."""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

__all__ = ["positional_keywords"]


def positional_keywords(*names: str) -> Callable[[F], F]:
    """Accept the keyword-only parameters ``names`` given positionally, in that order, after the
    positional ones (the signature before they became keyword-only), with a DeprecationWarning.

    The decorated function's signature (``inspect.signature``) is the new, keyword-only one.
    """
    def decorate(func: F) -> F:
        params = inspect.signature(func).parameters.values()
        count = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params)

        @functools.wraps(func)
        def call(*args: Any, **kwargs: Any) -> Any:
            if len(args) > count:
                extra = args[count:]
                if len(extra) > len(names):   # too many positionals: the function's own error
                    return func(*args, **kwargs)
                given = names[: len(extra)]
                for name, value in zip(given, extra, strict=True):
                    if name in kwargs:
                        raise TypeError(f"{func.__qualname__}() got multiple values for "
                                        f"argument {name!r}")
                    kwargs[name] = value
                warnings.warn(f"{func.__qualname__}: passing {', '.join(given)} positionally is "
                              f"deprecated and will be an error in the next release; pass "
                              f"{', '.join(f'{n}=...' for n in given)}",
                              DeprecationWarning, stacklevel=2)
                args = args[:count]
            return func(*args, **kwargs)

        return call  # type: ignore[return-value]

    return decorate
