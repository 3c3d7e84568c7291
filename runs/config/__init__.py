"""The input files: scenarios, thruster faults, campaigns, tunings and overrides, read and
validated.

``toml`` is the one reader of them (the file, typed tables, the one error style: file,
field, expectation, one line) and ``shipped`` the one resolver of shipped names; ``scenario``,
``faults``, ``campaign``, ``tuning`` and ``overrides`` each read one kind of file.
"""
