"""The pose search: the nominal pose that best survives its worst failure, and its objectives."""
