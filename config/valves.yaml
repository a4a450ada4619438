# softarm-valves: the valve-terminal bridge (SPEC 11; docs/VALVES.md is the
# reference of every key, its default and where to check it in Festo's manuals).
#
# This shipped example drives the terminal emulator on 127.0.0.1
# (`softarm emulate-valves --profile festo_cpx --port 1502`). A lab writes its
# own file with its terminal's address: terminal.host is required and has no
# default anywhere in the code.
terminal:
  host: 127.0.0.1          # REQUIRED: the terminal's address
  port: 1502               # the emulator's; a Festo terminal listens on 502
  unit_id: 1
  profile: festo_cpx       # festo_cpx | festo_vtem | generic
  rate: 200.0              # cycles per second [Hz]
  response_timeout: 0.02   # per Modbus request [s]
  scale: 10.0              # terminal units per kPa (Festo: mbar)
  offset: 0.0
  festo_cpx:               # the chosen profile's register map (defaults shown)
    output_address: 40001
    output_offset: 2       # output words of the CPX modules before the first VPPM
    write_function: 16
    input_address: 45392
    input_offset: 3
    read_function: 4
    range: [0.0, 600.0]    # VPPM 6 bar
chambers:
  valves: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # chamber j of the command -> valve index (5 segments)
limits:                    # the bridge's own, whatever the daemon sends
  max_pressure: 150.0      # [kPa], scalar or one per chamber: below the arm's burst pressure (controller p_max: 150)
  slew_rate: 2000.0        # [kPa/s], scalar or one per chamber
  vent_pressure: 50.0      # "vent": p_bias on every chamber, as the daemon's VENT [kPa]
safety:
  command_timeout: 0.1     # no valid command for this long -> vent [s]
  reconnect_initial: 0.1   # back-off after a lost connection [s], doubling ...
  reconnect_max: 2.0       # ... up to this [s]
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"
  channel_prefix: SOFTARM_
