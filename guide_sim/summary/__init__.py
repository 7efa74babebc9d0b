"""A trial's summary: the JSON contract (``TrialSummary``, every field declared once), the
metrics computed on its trajectory, and docs/summary.md generated from the declarations."""
