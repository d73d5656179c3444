"""Studies on top of the engine: the plug-in interface, its discovery, and the built-in ones.

* :mod:`twodof.studies.plugin` — :class:`~twodof.studies.plugin.Study`, what a study adds;
* :mod:`twodof.studies.discovery` — finding the studies, looking up what they add;
* ``belt``, ``arm``, ``qube`` — the three papers twodof reproduces, each a folder that
  registers through the same entry-point group a third-party study uses.
"""
