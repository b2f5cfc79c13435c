"""Segmenters (builtin, sam2, oracle), depth (sim, dam), masked depth, cameras, the per-tick pipeline."""
