"""The simulated cell as an OPC UA endpoint, and the adapter that drives any
such endpoint through `sim.protocol.CellProtocol` (docs/cell.md).

`server` serves a `sim.Cell` (namespace `urn:recall:cell`: the object `Cell`,
its PackML state machine in `packml`, its sensors as variables, its
operations as methods); `client.OpcUaCell` is the supervisor's side. The
wire format both speak (ops and readings as JSON, checked on arrival) is in
`wire`. asyncua is an optional dependency (`pip install 'recall[opcua]'`):
importing this package, `errors`, `packml` or `wire` does not need it, so
recall without the extra runs and says what to install when asked for a
remote cell.
"""
