"""The node graph's ROS-free parts, shared by the nodes, the orchestrator, the recorder and the
bag tools: each node's parameters (``parameters``), the core's values as contract messages
(``messages``), the time-only nodes' lookahead (``lookahead``) and the nodes' resource reports
(``resources``)."""
