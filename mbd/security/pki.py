"""A certificate authority and certificates for a deployment, with ``cryptography``.

:func:`init_security` writes, into one folder, a CA (``ca.pem``, its key
``ca-key.pem``), a certificate and key for each identity (``stack``,
``supervisor``, ``operator``, ``observer``) signed by it, random passwords, and
the matching security file (``security.toml``, :mod:`mbd.security.settings`).
Keys are ECDSA P-256 and every key and the security file are mode 0600.  The
stack's certificate names the hosts it is reached at (``hosts``: names or IP
addresses, always with ``localhost`` and ``127.0.0.1``), because a connecting
side checks the name (Zenoh's ``verify_name_on_connect``).  Each certificate's
common name is its identity.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import secrets
from pathlib import Path
from typing import Sequence

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from mbd.errors import UsageError
from mbd.security.settings import (
    CONTROL_ROLES,
    OBSERVER,
    OPERATOR,
    STACK,
    SUPERVISOR,
    Identity,
    TlsFiles,
    write_security,
)

__all__ = ["init_security", "IDENTITIES", "SECURITY_FILE"]

#: The identities ``mbd security init`` makes.
IDENTITIES = (STACK, SUPERVISOR, OPERATOR, OBSERVER)
#: The security file's name in the folder.
SECURITY_FILE = "security.toml"
_LOCAL = ("localhost", "127.0.0.1")


def _write(path: Path, data: bytes, private: bool) -> None:
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if private else 0o644)
    with os.fdopen(descriptor, "wb") as out:
        out.write(data)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )


def _names(hosts: Sequence[str]) -> list[x509.GeneralName]:
    names: list[x509.GeneralName] = []
    for host in dict.fromkeys(hosts):
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return names


def init_security(
    folder: str | os.PathLike[str],
    hosts: Sequence[str] = (),
    days: int = 825,
    force: bool = False,
    robots: Sequence[str] = (),
) -> Path:
    """Make the CA, the identities' certificates and passwords, and ``security.toml``; its path.

    Each robot of ``robots`` (a namespace) gets an identity ``supervisor-<robot>`` of its
    own that may control that robot and no other (``[access.robots]``).
    """
    from mbd.namespace import check_namespace

    for robot in robots:
        check_namespace(robot)
    where = Path(folder)
    target = where / SECURITY_FILE
    if target.exists() and not force:
        raise UsageError(f"{target} exists already (--force to replace it)")
    for host in hosts:
        if not host or any(c.isspace() for c in host):
            raise UsageError(f"--host {host!r} is not a host name or address")
    where.mkdir(parents=True, exist_ok=True, mode=0o700)
    now = datetime.datetime.now(datetime.timezone.utc)
    start, end = now - datetime.timedelta(minutes=5), now + datetime.timedelta(days=days)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"mbd CA {secrets.token_hex(4)}")])
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(end)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                key_cert_sign=True,
                crl_sign=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    _write(where / "ca.pem", ca.public_bytes(serialization.Encoding.PEM), private=False)
    _write(where / "ca-key.pem", _key_pem(ca_key), private=True)
    identities: dict[str, Identity] = {}
    for name in (*IDENTITIES, *(f"supervisor-{robot}" for robot in dict.fromkeys(robots))):
        key = ec.generate_private_key(ec.SECP256R1())
        alt = _names([*_LOCAL, *hosts] if name == STACK else [*_LOCAL, name])
        certificate = (
            x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
            .issuer_name(ca.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(end)
            .add_extension(x509.SubjectAlternativeName(alt), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(
                x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                critical=False,
            )
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
            .sign(ca_key, hashes.SHA256())
        )
        _write(where / f"{name}.pem", certificate.public_bytes(serialization.Encoding.PEM), private=False)
        _write(where / f"{name}-key.pem", _key_pem(key), private=True)
        identities[name] = Identity(name, secrets.token_urlsafe(24), where / f"{name}.pem", where / f"{name}-key.pem")
    header = (
        "mbd security file (mbd security init): TLS with mutual certificates, one password per identity,\n"
        "and who may control the stack.  Give it to every part: --security FILE or $MBD_SECURITY.\n"
        "A host that runs only a supervisor needs ca.pem, its own identity and this file with the\n"
        "other identities removed; keep ca-key.pem off the robot.  Each service of the stack joins as\n"
        "service-COMPONENT, with a password the launcher derives from stack's: it may use only its own keys."
    )
    write_security(
        target,
        identities,
        TlsFiles(where / "ca.pem", mutual=True),
        CONTROL_ROLES,
        header,
        {robot: [f"supervisor-{robot}", OPERATOR] for robot in robots},
    )
    return target
