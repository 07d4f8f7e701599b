"""A cache that forgets: a dict keeping only its ``size`` most recently used entries."""


class Bounded:
    """``get(key, make)``: the entry of ``key``, made by ``make()`` on a miss; past ``size``
    entries the least recently used one is dropped (a worker or a loader sees thousands of
    phenotypes or outfits in a paper-sized run: its caches must not grow with the run)."""

    def __init__(self, size):
        self.size, self._items = size, {}

    def get(self, key, make):
        if key in self._items:
            self._items[key] = self._items.pop(key)  # most recent last
        else:
            if len(self._items) >= self.size:
                del self._items[next(iter(self._items))]
            self._items[key] = make()
        return self._items[key]
