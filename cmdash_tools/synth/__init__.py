"""Labelled synthetic data: the field scene renderer, uniform surfaces, the warm-up simulator."""
