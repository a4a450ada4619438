"""`softarm view`: a run in Rerun, replayed from its log or live from the bus (SPEC 13).

- sources.py: where the messages come from (an .lcmlog, or a live LCM bus until a signal);
- scene.py: what is logged to Rerun per message (the arm through the model, the surfaces,
  x, x_d, x_t, the contact force, scalars per segment and chamber, state transitions);
- command.py: the subcommand.
"""
