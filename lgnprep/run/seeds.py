"""Seeds: every item's seed derives from the global seed and the item's key, never from order."""

import hashlib


def derive_seed(seed, key):
    """A 63-bit seed from a global seed and an item's key (stable across runs and machines)."""
    digest = hashlib.sha256(f"{int(seed)}:{key}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1
