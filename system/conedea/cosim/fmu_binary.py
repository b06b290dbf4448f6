"""pythonfmu's FMU binary (``binaries/linux64/<model>.so``) repaired and put behind conedea's FMI
front, while building.

1. **No abort at exit.** pythonfmu 0.7 keeps its interpreter guard in a static
   ``std::shared_ptr<PyState>`` and also resets it from an ``__attribute__((destructor))``
   function (``onLibraryUnload``). When the library is unloaded (``dlclose``, or ``exit``) the
   C++ runtime destroys the static first (``__cxa_atexit``), then the ``.fini_array`` entry resets
   the destroyed pointer again: a second release of a freed control block. What that corrupts
   depends on the heap, hence the intermittent ``corrupted double-linked list`` / ``free():
   corrupted unsorted chunks`` aborts at exit in C and Python hosts. The repair points that
   ``.fini_array`` entry (its ``R_X86_64_RELATIVE`` relocation) at ``__do_global_dtors_aux``, which
   is already there and guards itself against a second call: the static's own destructor alone
   releases the guard, once.
2. **conedea's FMI front** (``fmi_front.c``, compiled while building if a C compiler is there)
   becomes ``<model>.so`` and forwards every FMI call to pythonfmu's binary, renamed
   ``<model>_pythonfmu.so``. It answers the statuses the slaves ask for (pythonfmu knows only OK,
   discard from ``doStep`` and fatal), checks FMU states, refuses serialisation, and loads the
   Python library the FMUs were built with, global, before pythonfmu's binary: a host that is not a
   Python process needs no ``LD_PRELOAD`` (pythonfmu's binary leaves the Python C API unresolved,
   and Python's extension modules need its symbols global). In a Python host the library is
   already there.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sysconfig
from pathlib import Path

UNLOAD_HOOK = b"_ZN12_GLOBAL__N_115onLibraryUnloadEv"
HARMLESS = b"__do_global_dtors_aux"
R_X86_64_RELATIVE = 8


class _Elf:
    def __init__(self, data: bytes):
        if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
            raise ValueError("not a little-endian 64-bit ELF file")
        self.data = data
        shoff, = struct.unpack_from("<Q", data, 0x28)
        shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
        raw = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
        names = raw[shstrndx]
        self.sections = {}
        for sec in raw:
            start = names[4] + sec[0]
            name = data[start:data.index(b"\0", start)]
            self.sections[name] = sec  # (name, type, flags, addr, offset, size, link, info, align, entsize)

    def symbol(self, wanted: bytes) -> int | None:
        symtab, strtab = self.sections.get(b".symtab"), self.sections.get(b".strtab")
        if symtab is None or strtab is None:
            return None
        for off in range(symtab[4], symtab[4] + symtab[5], 24):
            name, _info, _other, _shndx, value, _size = struct.unpack_from("<IBBHQQ", self.data, off)
            start = strtab[4] + name
            if self.data[start:self.data.index(b"\0", start)] == wanted:
                return value
        return None


def neutralise_unload_hook(data: bytes) -> tuple[bytes, bool]:
    """``data`` with the ``.fini_array`` entry of ``onLibraryUnload`` pointed at the harmless
    ``__do_global_dtors_aux``; returns ``(data, patched)`` (unchanged if the hook is not found)."""
    elf = _Elf(data)
    hook, harmless = elf.symbol(UNLOAD_HOOK), elf.symbol(HARMLESS)
    fini, rela = elf.sections.get(b".fini_array"), elf.sections.get(b".rela.dyn")
    if None in (hook, harmless, fini, rela):
        return data, False
    out = bytearray(data)
    patched = False
    for off in range(rela[4], rela[4] + rela[5], 24):
        r_offset, r_info, r_addend = struct.unpack_from("<QQq", data, off)
        if (r_info & 0xFFFFFFFF) == R_X86_64_RELATIVE and fini[3] <= r_offset < fini[3] + fini[5] \
                and r_addend == hook:
            struct.pack_into("<q", out, off + 16, harmless)
            slot = fini[4] + (r_offset - fini[3])  # the slot's own bytes, if the linker filled them
            if struct.unpack_from("<Q", data, slot)[0] == hook:
                struct.pack_into("<Q", out, slot, harmless)
            patched = True
    return bytes(out), patched


def libpython() -> Path | None:
    """The shared Python library of this interpreter, or None (a static build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (libdir / name).is_file():
            return libdir / name
    return None


FRONT_SOURCE = Path(__file__).resolve().parent / "fmi_front.c"
INNER_SUFFIX = "_pythonfmu.so"


def build_front(folder: Path) -> tuple[Path | None, str | None]:
    """Compile ``fmi_front.c`` (conedea's FMI front of a pythonfmu binary, see its comment) into
    ``folder``; returns ``(path, why_not)``."""
    lib = libpython()
    cc = shutil.which("cc") or shutil.which("gcc")
    if lib is None:
        return None, "this Python has no shared libpython"
    if cc is None:
        return None, "no C compiler (cc)"
    out = Path(folder) / "conedea_fmi_front.so"
    run = subprocess.run([cc, "-shared", "-fPIC", "-O2", "-o", str(out), str(FRONT_SOURCE),
                          f'-DCONEDEA_LIBPYTHON="{lib}"', "-ldl"], capture_output=True, text=True)
    if run.returncode != 0:
        return None, f"compiling the FMI front failed: {run.stderr.strip()[-300:]}"
    return out, None


def install(entries: dict[str, bytes], model: str, front: bytes | None) -> list[str]:
    """Repair ``binaries/linux64/<model>.so`` in the archive ``entries`` and, with ``front``, put
    the front in its place and pythonfmu's binary beside it (``<model>_pythonfmu.so``); returns the
    notes of what could not be done."""
    name = f"binaries/linux64/{model}.so"
    if name not in entries:
        return [f"{name} not in the FMU"]
    data, patched = neutralise_unload_hook(entries[name])
    notes = [] if patched else ["pythonfmu's unload hook not found (a pythonfmu other than 0.7?): left as it is"]
    if front is None:
        entries[name] = data
        notes.append("no FMI front: refusals answer fmi2OK with their log message, and a host that is "
                     "not a Python process must preload libpython")
    else:
        entries[name] = front
        entries[f"binaries/linux64/{model}{INNER_SUFFIX}"] = data
    return notes
