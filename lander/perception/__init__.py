"""Perception: from a grey image to the pad's pose (markers → one PnP over the whole layout)."""
