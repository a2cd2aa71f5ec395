"""Chapter 3's analyses: blocked regions, the Lie algebra rank condition, Lemma 4."""

from gaitstop.analysis.blocked import blocked_regions
from gaitstop.analysis.larc import LarcResult, larc
from gaitstop.analysis.lemma4 import Lemma4Result, lemma4

__all__ = ["LarcResult", "Lemma4Result", "blocked_regions", "larc", "lemma4"]
