"""The camera cluster: the paper's PC cluster (one PC per camera, one for the fusion)
on Zenoh.

``wire``: the key expressions and the versioned encoding of every message;
``transport``: where the sessions listen, how they find each other and the TLS keys;
``node``: one camera's capture and analysis (``kickcap node``); ``fusion``: the
records grouped by capture time and fused (``kickcap fuse``). docs/cluster.md is the
user's side of it.
"""
