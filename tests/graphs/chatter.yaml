# Test graph: a talker and a listener (test-only node scripts), remapped onto one topic.
description: talker -> listener over a remapped topic
nodes:
  - name: talker
    executable: ../nodes/talker.py
    plugin: ../nodes/talker.py:TalkerNode
    parameters:
      - talker_params.yaml
      - {rate_hz: 20.0}
    remappings: {chatter: /remapped/chatter}
  - name: listener
    executable: ../nodes/listener.py
    plugin: ../nodes/listener.py:ListenerNode
    remappings: {chatter: /remapped/chatter}
