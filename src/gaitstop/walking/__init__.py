"""Walking: the single-support walker, its impact map, HZD control and periodic gaits."""

from gaitstop.walking.walker import Walker, load_walker

__all__ = ["Walker", "load_walker"]
