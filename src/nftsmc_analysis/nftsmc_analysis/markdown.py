"""Generated sections of hand-written markdown documents.

A section lives between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->``;
regenerating it keeps the prose around it.
"""

__all__ = ['replace_section', 'update_file']


def replace_section(text, name, section):
    """Put ``section`` between the NAME markers of ``text`` (appending them if absent)."""
    begin, end = f'<!-- {name}:begin -->', f'<!-- {name}:end -->'
    block = f'{begin}\n{section}\n{end}'
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        return head + block + rest.split(end, 1)[1]
    return text.rstrip('\n') + '\n\n' + block + '\n'


def update_file(path, name, section, title):
    """Rewrite the NAME section of the file at ``path`` (created with ``title`` if absent)."""
    try:
        with open(path) as stream:
            text = stream.read()
    except FileNotFoundError:
        text = f'# {title}\n'
    with open(path, 'w') as stream:
        stream.write(replace_section(text, name, section))
