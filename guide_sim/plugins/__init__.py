"""Plug-in guides (``package.module:Class``): each in a forked process of its own behind a
checked boundary (import, construction, each ``command()``, a time limit), its Commands as
plain data checked and rebuilt from the trial's own records."""
