"""A throwaway certificate authority and certificates for Zenoh's mutual TLS, made with `openssl`.

For tests and a first deployment. The common name (CN) of each certificate is the station's id: the
robot's access control (zsession.robot_acl) names operators by it. A real site keeps the CA key offline
and signs each station's request (docs/remote.md, "Certificates").

    python -m palmpick.remote.pki DIR robot-r1 op-alice op-bob [--ip 192.168.1.20]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

from palmpick.errors import DeviceNotFound
from palmpick.remote.keys import check_name


def _openssl() -> str:
    exe = shutil.which("openssl")
    if exe is None:
        raise DeviceNotFound("openssl is not installed (apt-get install openssl): it makes the certificates")
    return exe


def _run(*args: str) -> None:
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args[:3])}...: {proc.stderr.strip()}")


def _new_key(exe: str, key: Path, out: Path, subject: str, *extra: str) -> None:
    """`openssl req` with a new P-256 key (unencrypted: the station reads it at start), written to `key`:
    a certificate request in `out`, or with `-x509` (in `extra`) a self-signed certificate."""
    _run(
        exe,
        "req",
        *extra,
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:prime256v1",
        "-nodes",
        "-keyout",
        str(key),
        "-out",
        str(out),
        "-subj",
        subject,
    )


def make_ca(out: Path, days: int = 30) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    key, pem = out / "ca.key", out / "ca.pem"
    _new_key(_openssl(), key, pem, "/CN=palmpick-ca", "-x509", "-days", str(days))
    key.chmod(0o600)
    return key, pem


def make_cert(
    out: Path, name: str, ips: tuple[str, ...] = (), dns: tuple[str, ...] = (), days: int = 30
) -> tuple[Path, Path]:
    """A key and a certificate with CN=name, signed by out/ca.*, valid as TLS server and client."""
    check_name(name, "station id")
    exe = _openssl()
    key, csr, pem, ext = (out / f"{name}.{s}" for s in ("key", "csr", "pem", "ext"))
    _new_key(exe, key, csr, f"/CN={name}")
    san = [
        "DNS:localhost",
        "IP:127.0.0.1",
        f"DNS:{name}",
        *(f"DNS:{d}" for d in dns),
        *(f"IP:{i}" for i in ips),
    ]
    ext.write_text(
        f"subjectAltName={','.join(dict.fromkeys(san))}\nbasicConstraints=CA:FALSE\n"
        "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n"
    )
    _run(
        exe,
        "x509",
        "-req",
        "-in",
        str(csr),
        "-CA",
        str(out / "ca.pem"),
        "-CAkey",
        str(out / "ca.key"),
        "-CAcreateserial",
        "-out",
        str(pem),
        "-days",
        str(days),
        "-extfile",
        str(ext),
    )
    key.chmod(0o600)
    csr.unlink()
    ext.unlink()
    return key, pem


def make_pki(out: str | Path, names: list[str], ips: tuple[str, ...] = ()) -> Path:
    """A CA in `out` and one certificate per name; returns `out`."""
    out = Path(out)
    if not (out / "ca.pem").exists():
        make_ca(out)
    for n in names:
        make_cert(out, n, ips)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m palmpick.remote.pki", description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("names", nargs="+", help="station ids (certificate common names)")
    p.add_argument("--ip", action="append", default=[], help="an address the robot station listens on")
    a = p.parse_args(argv)
    make_pki(a.dir, a.names, tuple(a.ip))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
