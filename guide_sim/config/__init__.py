"""A trial's configuration: every parameter record gathered, frozen and checked
(``TrialConfig``), its dotted keys (``--set``), which keys each guide and visitor reads, and
docs/configuration.md generated from the records."""
