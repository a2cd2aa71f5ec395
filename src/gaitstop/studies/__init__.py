"""The scripted studies: where their results go, and how to rerun them (``gaitstop reproduce``)."""
