"""API tokens: a random secret shown once, stored only as its SHA-256."""

from __future__ import annotations

import hashlib
import hmac
import secrets

__all__ = ["new_secret", "token_hash", "same_hash"]


def new_secret() -> str:
    """A new token: 32 random bytes, URL-safe text (43 characters)."""
    return secrets.token_urlsafe(32)


def token_hash(secret: str) -> str:
    """The stored form of ``secret``: its SHA-256 as 64 hex digits."""
    return hashlib.sha256(secret.encode()).hexdigest()


def same_hash(a: str, b: str) -> bool:
    """Whether two hashes are equal, in time independent of where they differ."""
    return hmac.compare_digest(a.encode(), b.encode())
