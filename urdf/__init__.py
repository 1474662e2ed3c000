"""URDF descriptions of the bundled robots (package data, generated; see ``make urdf``)."""
