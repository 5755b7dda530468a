"""Offline reports of a recorded run: metrics, figures and the checks that judge a run."""
