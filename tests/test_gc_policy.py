"""The run's GC policy (seiko_drake.gc_policy): one collection, then the survivors frozen
(later collections skip them), and handed back at the end of the run."""
import gc

from seiko_drake.gc_policy import release_heap, settle_heap


def test_settle_freezes_the_survivors_and_release_hands_them_back():
    keep = [[i] for i in range(1000)]          # long-lived tracked objects
    try:
        frozen = settle_heap()
        assert frozen == gc.get_freeze_count() >= len(keep)
        assert all(not any(o is k for k in keep[:3]) for o in gc.get_objects())
    finally:
        release_heap()
    assert gc.get_freeze_count() == 0
    tracked = {id(o) for o in gc.get_objects()}
    assert all(id(k) in tracked for k in keep[:3])
