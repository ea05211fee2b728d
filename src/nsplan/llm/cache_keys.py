"""The cache's keys: one hash per (model, request), one per sample of it.

Kept apart from the store and the wrapper because a key's meaning is a promise to every
cache file ever written: change it only together with ``KEY_VERSION``.
"""

from __future__ import annotations

import hashlib
import json

from nsplan.llm.types import LLMRequest, ModelIdentity

__all__ = ["KEY_VERSION", "canonical_json", "request_key", "sample_key"]

#: Bumped whenever the meaning of a key changes, so old entries can never answer new requests.
KEY_VERSION = 1


def canonical_json(data: object) -> str:
    """Return one spelling of ``data`` as JSON (sorted keys, no spaces, no NaN).

    Hashes and stored digests are computed over this text, so equal data gives equal bytes.
    """
    return json.dumps(
        data, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    )


def request_key(identity: ModelIdentity, request: LLMRequest) -> str:
    """Return the hash naming a request to a model (independent of n and first_sample)."""
    payload = {"v": KEY_VERSION, "identity": identity.to_record(), "request": request.cache_form()}
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def sample_key(req_key: str, index: int) -> str:
    """Return the cache key of sample ``index`` of the request named ``req_key``."""
    return hashlib.sha256(f"{req_key}/{index}".encode()).hexdigest()
