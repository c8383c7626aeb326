"""Evaluation: paired-seed episodes of any policy on the batched simulator, and their metrics."""
