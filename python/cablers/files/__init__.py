"""Reading run files and study files (internal).

- :mod:`cablers.files.toml`: the one TOML reader: parsing with one-line errors
  (:class:`ConfigError`), the line of every key, unknown-key hints;
- :mod:`cablers.files.params`: the ``[params]`` table and the model tables ``[travel]``,
  ``[sway]``, ``[sway_filter]`` shared by run files (:mod:`cablers.config`) and study files
  (:func:`cablers.design.load_study`).
"""

from cablers.files.toml import ConfigError, TomlFile, parse_toml, read_text

__all__ = ["ConfigError", "TomlFile", "parse_toml", "read_text"]
