"""Hostile inputs shared by the bad-input table and the XML-safety tests."""

from __future__ import annotations

from pathlib import Path

XACRO_NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'

#: Nested entities that would expand to 10^10 characters; valid as a URDF and as a xacro file.
BILLION_LAUGHS = f"""<?xml version="1.0"?>
<!DOCTYPE robot [
 <!ENTITY a "aaaaaaaaaa">
 <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
 <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
 <!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">
 <!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;">
 <!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">
 <!ENTITY g "&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;">
 <!ENTITY h "&g;&g;&g;&g;&g;&g;&g;&g;&g;&g;">
 <!ENTITY i "&h;&h;&h;&h;&h;&h;&h;&h;&h;&h;">
]>
<robot name="lol" {XACRO_NS}><link name="&i;"/></robot>
"""

#: Python that creates the file named by ``{}`` if anything evaluates it.
CODE = "__import__('os').system('touch {}')"


def external_entity(secret: Path) -> str:
    """A robot whose text would include the file ``secret`` (an external entity)."""
    return (f'<?xml version="1.0"?>\n<!DOCTYPE robot [ <!ENTITY s SYSTEM "file://{secret}"> ]>\n'
            f'<robot name="xxe" {XACRO_NS}><link name="a"/>&s;</robot>\n')
