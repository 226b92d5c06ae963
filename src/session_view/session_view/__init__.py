"""The live session view: what the operator watches while a person trains (docs/session_view.md).

``session_view`` subscribes to the graph's topics with the contract QoS and serves a live page
(Bokeh's server, with its own BokehJS: no internet): the session, J with β_l/β_u, the landscape
g(φ) and its kernel values over the strides, the ankle against θ_d(φ̂), the torque and the
plant's limits and faults. Cores: :mod:`.state` (the buffers) and :mod:`.panels` (what each plot
shows), plain Python; :mod:`.page` (the Bokeh document) and :mod:`.server` (its web server, on its
own thread); the node, :mod:`.view_node`, is a thin wrapper.
"""
