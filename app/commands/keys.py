"""``kickcap keys --out DIR``: the certificates that let a rig's nodes and fusion talk
beyond loopback (TLS with certificates on both sides; docs/cluster.md)."""

from __future__ import annotations

from pathlib import Path

from mocap.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("keys", help="make the TLS certificates for a cluster beyond loopback")
    p.add_argument("--out", required=True, help="folder to write ca.pem, ca.key, kickcap.pem "
                   "and kickcap.key to")
    p.add_argument("--days", type=int, default=825, help="validity (default %(default)s)")
    p.add_argument("--force", action="store_true", help="replace keys already there")
    p.set_defaults(func=run)


def run(args) -> int:
    from app.nodes.transport import make_keys

    out = Path(args.out)
    if (out / "ca.pem").exists() and not args.force:
        raise InputError(f"--out {out}: keys are already there (the rig's machines hold "
                         f"them); add --force to make new ones")
    if args.days < 1:
        raise InputError(f"--days: expected a positive number of days, got {args.days}")
    files = make_keys(out, args.days)
    print(f"wrote {', '.join(str(f) for f in files)}")
    print(f"copy {out}/ca.pem, kickcap.pem and kickcap.key to every machine of the rig "
          f"(keep ca.key off them); give --keys {out} to 'kickcap fuse' and every "
          f"'kickcap node'")
    return 0
