"""`softarm export`: a run's .lcmlog into the files other tools read (SPEC 13).

- MCAP (mcap_writer.py): JSON-encoded messages with a JSON Schema per LCM type,
  one MCAP channel per LCM channel, for Foxglove and PlotJuggler.
- CSV / Parquet (tables.py): one table per channel, one row per message, the
  fields flattened to named columns (flatten.py).

The LCM type of each event is found from its fingerprint (the first 8 bytes of
every encoded message) among the generated softarm types (schema.py), so a new
.lcm type needs no code here. command.py is the command line.
"""
