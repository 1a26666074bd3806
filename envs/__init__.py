"""Gymnasium environments over gat_sim."""
