"""Opening the cluster's Zenoh sessions: where they listen, how they find each other,
and the keys that let them in.

The fusion is a Zenoh *router*: it listens on one port (``--listen``, default
``127.0.0.1:7447``) and every camera node is a *client* of it, so a rig needs one open
port, on the fusion's machine; the nodes' messages to each other (the floor blocks)
pass through it. A node given no ``--fusion`` finds it by Zenoh's multicast scouting
(224.0.0.224:7446 UDP).

Security: without keys everything stays on loopback; the fusion refuses to listen
elsewhere, a node refuses to connect elsewhere. With ``--keys DIR`` (made by
``kickcap keys``) the link is TLS with certificates on both sides (mutual TLS): the
rig's own certificate authority signs one certificate that every machine of the rig
holds, and a peer without a certificate of that authority cannot open a link, so it
is never heard.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
from pathlib import Path

from mocap.errors import InputError

DEFAULT_PORT = 7447
KEY_FILES = ("ca.pem", "kickcap.pem", "kickcap.key")


def split_address(text: str, what: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``[v6]:PORT``) -> (host, port), or InputError naming ``what``."""
    host, sep, port = str(text).rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise InputError(f"{what}: expected HOST:PORT (e.g. 127.0.0.1:{DEFAULT_PORT}), "
                         f"got {text!r}")
    return host, int(port)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _endpoint(host: str, port: int, tls: bool) -> str:
    h = f"[{host}]" if ":" in host else host
    return f"{'tls' if tls else 'tcp'}/{h}:{port}"


def check_keys(folder: str | Path) -> Path:
    """The keys folder, or InputError naming what is missing."""
    folder = Path(folder)
    missing = [f for f in KEY_FILES if not (folder / f).is_file()]
    if missing:
        raise InputError(f"--keys {folder}: missing {', '.join(missing)} (make them with "
                         f"'kickcap keys --out {folder}')")
    return folder


def _tls(conf, keys: Path) -> None:
    k = {n: str((keys / n).resolve()) for n in KEY_FILES}
    tls = {"root_ca_certificate": k["ca.pem"], "enable_mtls": True,
           "listen_certificate": k["kickcap.pem"], "listen_private_key": k["kickcap.key"],
           "connect_certificate": k["kickcap.pem"], "connect_private_key": k["kickcap.key"],
           # the rig's own authority vouches for every peer (mutual TLS); one certificate
           # serves every machine, so the host name it names is not checked
           "verify_name_on_connect": False}
    conf.insert_json5("transport/link/tls", json.dumps(tls))
    # TLS links only: a scouted plain-TCP router (anyone's) is never connected to
    conf.insert_json5("transport/link/protocols", '["tls"]')


def fusion_config(listen: str, keys: str | Path | None, scouting: bool = True):
    """The fusion's Zenoh configuration: a router on ``listen``."""
    import zenoh

    host, port = split_address(listen, "--listen")
    if keys is None and not is_loopback(host):
        raise InputError(f"--listen {listen}: beyond loopback the cluster needs keys "
                         f"(make them with 'kickcap keys --out keys', then give --keys keys "
                         f"to the fusion and to every node)")
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([_endpoint(host, port, keys is not None)]))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(scouting))
    if is_loopback(host):
        conf.insert_json5("scouting/multicast/interface", '"lo"')
    if keys is not None:
        _tls(conf, check_keys(keys))
    return conf


def node_config(fusion: str | None, keys: str | Path | None, timeout_s: float = 20.0):
    """A node's Zenoh configuration: a client of the fusion at ``fusion`` (HOST:PORT),
    or of the one scouting finds, trying for ``timeout_s`` (a fusion started after its
    nodes is found)."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/timeout_ms", str(int(timeout_s * 1000)))
    conf.insert_json5("scouting/timeout", str(int(timeout_s * 1000)))
    if fusion is not None:
        host, port = split_address(fusion, "--fusion")
        if keys is None and not is_loopback(host):
            raise InputError(f"--fusion {fusion}: beyond loopback the cluster needs keys "
                             f"(give --keys DIR, the folder 'kickcap keys' made)")
        conf.insert_json5("connect/endpoints",
                          json.dumps([_endpoint(host, port, keys is not None)]))
        conf.insert_json5("scouting/multicast/enabled", "false")
    else:
        # a node is the fusion's client only: never a peer that scouting also finds
        # (a program reading the poses, say)
        conf.insert_json5("scouting/multicast/autoconnect", '{"client": ["router"]}')
        if keys is None:
            # scouting on loopback only: without keys the cluster never leaves this host
            conf.insert_json5("scouting/multicast/interface", '"lo"')
    if keys is not None:
        _tls(conf, check_keys(keys))
    return conf


def open_session(conf, what: str):
    """``zenoh.open`` with an error that says what could not be opened."""
    import zenoh

    try:
        return zenoh.open(conf)
    except zenoh.ZError as err:
        raise OSError(f"{what}: {err}") from None


# --- kickcap keys ---------------------------------------------------------------------

def make_keys(out: str | Path, days: int = 825) -> list[Path]:
    """A rig's certificate authority and the one certificate its machines share.

    Writes ``ca.pem`` (the authority's certificate), ``ca.key`` (its private key: keep
    it to sign again, copy it nowhere), ``kickcap.pem`` and ``kickcap.key`` (the
    certificate and key every node and the fusion hold). Returns the files written.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.timezone.utc)
    until = now + datetime.timedelta(days=days)

    def name(cn):
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(name("kickcap rig authority"))
          .issuer_name(name("kickcap rig authority")).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(now)
          .not_valid_after(until)
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(False, False, False, False, False, True, True, False,
                                       False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    key = ec.generate_private_key(ec.SECP256R1())
    alt = x509.SubjectAlternativeName([x509.DNSName("localhost"), x509.DNSName("kickcap"),
                                       x509.IPAddress(ipaddress.ip_address("127.0.0.1"))])
    cert = (x509.CertificateBuilder().subject_name(name("kickcap"))
            .issuer_name(ca.subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now)
            .not_valid_after(until).add_extension(alt, critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH,
                                                  x509.oid.ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .sign(ca_key, hashes.SHA256()))

    def pem_key(k):
        return k.private_bytes(serialization.Encoding.PEM,
                               serialization.PrivateFormat.PKCS8,
                               serialization.NoEncryption())

    files = {"ca.pem": ca.public_bytes(serialization.Encoding.PEM), "ca.key": pem_key(ca_key),
             "kickcap.pem": cert.public_bytes(serialization.Encoding.PEM),
             "kickcap.key": pem_key(key)}
    written = []
    for fname, data in files.items():
        path = out / fname
        mode = 0o600 if fname.endswith(".key") else 0o644  # keys never readable by others
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(path, mode)
        written.append(path)
    return written
