"""The suite's small FMI layer over pythonfmu.

- :mod:`.units`: the SI unit table behind every ``unit`` attribute;
- :mod:`.slave`: :class:`~.slave.SuiteSlave`, the base of every wrapper (parameter sets as FMI
  parameters, schema-clean model descriptions, errors turned into FMI statuses);
- :mod:`.osp`: OSP-IS ``OspModelDescription`` writer and checks (build time only: needs lxml,
  and is not carried inside the FMUs).
"""
