"""The generated tables of the docs: parameters (the schema), topics and nodes (the topic
contract, nftsmc_ros.topics).  ``nftsmc tables NAME [--update FILE]`` prints or rewrites
them; tests/docs fails when a document's table differs."""
from nftsmc_core import params as schema
from nftsmc_recorder.recorder_node import RECORDED_TOPICS
from nftsmc_ros.topics import LOOP_NODES, TOPICS, field_text, qos_text

__all__ = ['TABLES', 'topics_table', 'nodes_table']


def _names(pairs):
    return ', '.join(f'{node}' + (f' ({note})' if note else '') for node, note in pairs)


def topics_table():
    """Every topic of the loop: type, fields, QoS (readers' profile, realtime / lockstep),
    rate, writers and readers."""
    rows = ['| topic | type | fields | QoS realtime / lockstep | rate | from | read by |',
            '|---|---|---|---|---|---|---|']
    for topic in TOPICS:
        writers = 'every loop node' if len(topic.writers) == 3 else _names(topic.writers)
        rows.append(f'| `{topic.name}` | {topic.type} | {field_text(topic)} | '
                    f'{qos_text(topic)} | {topic.rate} | {writers} | '
                    f'{_names(topic.readers) or "—"} |')
    return '\n'.join(rows)


def _topics_of(node, side):
    found = []
    for topic in TOPICS:
        for name, note in getattr(topic, side):
            if name == node:
                found.append(f'`{topic.name}`' + (f' ({note})' if note else ''))
    return ', '.join(found)


def nodes_table():
    """The executables: each loop node's subscriptions and publications, the recorder's."""
    rows = ['| executable | node | subscribes | publishes |', '|---|---|---|---|']
    for node in LOOP_NODES:
        rows.append(f'| `nftsmc_{node} {node}_node` | `{node}` | {_topics_of(node, "readers")} '
                    f'| {_topics_of(node, "writers")} |')
    relative = {topic.name for topic in TOPICS if not topic.name.startswith('/')}
    recorded = ', '.join(f'`{name.lstrip("/") if name.lstrip("/") in relative else name}`'
                         for name in RECORDED_TOPICS)
    rows.append(f'| `nftsmc_recorder recorder_node` | `nftsmc_recorder` | {recorded} '
                '| a rosbag2 bag (MCAP) |')
    rows.append('| `nftsmc_bringup composed` | `plant`, `observer`, `controller` | '
                '(the three loop nodes above, in one process, one executor) | |')
    return '\n'.join(rows)

#: name -> (generator, marker of its section, title of a new file)
TABLES = {'parameters': (schema.markdown_table, 'params', 'Parameters'),
          'topics': (topics_table, 'topics', 'Topics'),
          'nodes': (nodes_table, 'nodes', 'Nodes')}
