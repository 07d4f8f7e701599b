from lgnprep.run.bounded import Bounded


def test_keeps_the_most_recently_used_entries_and_makes_each_once():
    made = []
    cache = Bounded(2)

    def get(key):
        return cache.get(key, lambda: made.append(key) or key * 10)

    assert [get(1), get(2), get(1)] == [10, 20, 10] and made == [1, 2]
    get(3)  # drops 2, the least recently used
    assert [get(1), get(3)] == [10, 30] and made == [1, 2, 3]
    get(2)
    assert made == [1, 2, 3, 2]
