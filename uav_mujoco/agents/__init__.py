"""Agents: the shared Conv3d features extractor, SB3 model factories, weight transfer and callbacks."""
