"""`pvtol cache`: where the compiled code is kept, how much of it, and how to clear it."""

from __future__ import annotations

VALUE_OPTIONS = ()


def add_parser(sub) -> None:
    p = sub.add_parser(
        "cache",
        allow_abbrev=False,
        help="where the compiled-code cache is; --clear empties it",
        description="pvtol compiles its simulator on first use (once) and keeps the machine "
        "code in a per-user cache folder (set PVTOL_CACHE_DIR to choose another), one "
        "subfolder per Python, numba and pvtol source. Prints the folder, its size and "
        "the subfolders; --clear deletes them (they are rebuilt on next use).",
    )
    p.add_argument("--clear", action="store_true", help="delete the compiled code of every pvtol version")
    p.set_defaults(run=run)


def run(args) -> int:
    from .._jit import ENV, cache_info, clear_cache

    if args.clear:
        n = clear_cache()
        print(f"removed {n} folder{'s' if n != 1 else ''} of compiled code from {cache_info()['root']}", flush=True)
        return 0
    info = cache_info()
    print(f"cache folder: {info['root']} (set {ENV} to change it)")
    print(f"this installation compiles into: {info['current']}")
    print(f"{len(info['folders'])} folder(s), {info['files']} file(s), {info['bytes'] / 1e6:.1f} MB", flush=True)
    return 0
