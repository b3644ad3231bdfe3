"""Readers of converted datasets: the training loader (also `dataengine.loader`), episode inspection in
rerun (view) and sample plots."""
