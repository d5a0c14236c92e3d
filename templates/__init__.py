"""The templates of the generated files, installed as package data of ``mpci_codegen.templates``.

They are read with :mod:`importlib.resources` by :mod:`mpci_codegen.emit.c_text`; this
file only makes the folder a package, so that an installed wheel carries them.
"""
