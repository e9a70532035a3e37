"""The interfaces' codecs: pdf_planner_msgs messages <-> the core's types and CDR payloads.

Not nodes: the nodes, the report and the benchmarks use them alike. One naming pattern:
encode_<what> builds a message (or its CDR payload) from the core's values, decode_<what> reads
one back, validating it (ValueError naming the field).
"""
