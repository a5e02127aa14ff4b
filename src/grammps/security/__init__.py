"""Fleet security: certificates (:mod:`grammps.security.certs`) and the Zenoh TLS and
access-control configuration generated from a scenario (:mod:`grammps.security.acl`)."""
