"""The encoding cache of fast-path answers: by identity, the most recent kept."""

from __future__ import annotations

from pydantic import BaseModel, Field

from tools.encoding import EncodingCache


class _Out(BaseModel):
    n: int = Field(description="the number")


def test_the_encoding_cache_goes_by_identity_and_keeps_the_most_recent() -> None:
    cache = EncodingCache(size=2)
    a, a_equal, b, c = _Out(n=1), _Out(n=1), _Out(n=2), _Out(n=3)
    cache.put(a, ({"n": 1}, '{"n":1}'))
    assert cache.get(a) == ({"n": 1}, '{"n":1}')
    assert cache.get(a_equal) is None  # equal is not enough: only the very instance handed back again
    cache.put(b, ({"n": 2}, '{"n":2}'))
    cache.get(a)  # a is now the most recent
    cache.put(c, ({"n": 3}, '{"n":3}'))
    assert cache.get(b) is None and cache.get(a) is not None and cache.get(c) is not None
