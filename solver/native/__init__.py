"""C compiled at run time: the build, cache and load mechanism shared by ``solver.hybrid``
(its real-time cycle) and ``hardware.canbus`` (the CRC of the cyclic PDOs).

:mod:`library` compiles a C source with gcc into a shared library cached under a build
directory (keyed by a hash of the source, compiler, flags and versions; verified by a sha256
sidecar; rebuilt when missing, corrupt or rejected by the loader); :mod:`errors` holds its
one exception, :class:`CompilationError`.
"""
