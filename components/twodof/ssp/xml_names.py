"""The XML of an SSP's documents, as twodof writes and reads it.

What the export (:mod:`twodof.ssp.export`), the import (:mod:`twodof.ssp.importer`) and twodof's own
annotation (:mod:`twodof.ssp.annotation`) share, so that none of them imports another to
have it:

* numbers: :func:`real_text` writes an ``xs:double`` that reads back as the same double,
  :func:`double` reads one (and :func:`boolean` an ``xs:boolean``);
* places: every message of the import names the file and the element by its path in the
  document (:class:`At`: ``ssd:System 'root'/ssd:Connection[2]/@startConnector``), the
  elements named by the prefixes of a :class:`Vocabulary` (:data:`SSP_VOCABULARY`: those
  of the SSP 1.0 standard);
* the form: an element's children and attributes are checked as they are read
  (:meth:`Vocabulary.children`, :func:`attributes`, :func:`required`); an unknown one is
  refused in one :class:`~twodof.errors.ConfigError` line at its place.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from xml.etree import ElementTree as ET

from twodof.errors import ConfigError

__all__ = ["SSP_VOCABULARY", "At", "Vocabulary", "attributes", "boolean", "double",
           "real_text", "required"]

_DOUBLE_RE = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?INF|NaN")


def real_text(value: float) -> str:
    """Return the ``xs:double`` text of a number, which reads back as the same double.

    Parameters
    ----------
    value : float
        Any double, NaN and the infinities included.

    Returns
    -------
    str
        ``repr`` of the double (``0.1``, ``1e-05``), or ``NaN``, ``INF``, ``-INF``.
    """
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)


@dataclass(frozen=True)
class At:
    """Where something was written: the file as shown in messages and the element path.

    Attributes
    ----------
    file : str
        The document as messages name it (``loop.ssp: SystemStructure.ssd``).
    where : str
        The element's path in it (``ssd:System 'root'/ssd:Elements``), empty for the root.
    """

    file: str
    where: str

    def error(self, reason: str, value: Any = None) -> ConfigError:
        """Return a one-line ConfigError at this place."""
        if value is None:
            return ConfigError(reason, key=self.where or None, file=self.file)
        return ConfigError(reason, key=self.where or None, value=value, file=self.file)

    def child(self, label: str) -> At:
        """Return the place of a child element."""
        return At(self.file, f"{self.where}/{label}" if self.where else label)

    def attr(self, name: str) -> At:
        """Return the place of one of the element's attributes (``.../@stepSize``)."""
        return self.child(f"@{name}")


@dataclass(frozen=True)
class Vocabulary:
    """The names a reader gives the elements of a document, in its checks and messages.

    Attributes
    ----------
    prefixes : mapping of str to str
        Namespace URI → the prefix its elements are named with (``ssd:System``); an element
        of another namespace is named ``System (namespace URI)``.
    counted : tuple of str
        Elements without a ``name`` attribute that messages tell apart by their position
        among their siblings of the same tag (``ssd:Connection[2]``).
    """

    prefixes: Mapping[str, str]
    counted: tuple[str, ...]

    def with_namespace(self, uri: str, prefix: str, counted: Sequence[str] = ()
                       ) -> Vocabulary:
        """Return this vocabulary with one namespace more (a tool's own annotation).

        Parameters
        ----------
        uri, prefix : str
            The namespace and the prefix its elements are named with.
        counted : sequence of str
            Its elements told apart by their position (``twodof:Limit``), as in
            :attr:`counted`.

        Returns
        -------
        Vocabulary
            A new vocabulary; this one is unchanged.
        """
        return Vocabulary({**self.prefixes, uri: prefix}, (*self.counted, *counted))

    def tag(self, element: ET.Element) -> str:
        """Return ``ssd:System`` for an element of a known namespace, else the local name."""
        tag = element.tag if isinstance(element.tag, str) else ""
        if tag.startswith("{"):
            uri, _, local = tag[1:].partition("}")
            prefix = self.prefixes.get(uri)
            return f"{prefix}:{local}" if prefix else f"{local} (namespace {uri})"
        return tag

    def label(self, element: ET.Element) -> str:
        """Return the element's tag and its name, if it has one (``ssd:System 'root'``)."""
        name = element.get("name")
        return f"{self.tag(element)} {name!r}" if name is not None else self.tag(element)

    def children(self, element: ET.Element, at: At, read: Sequence[str],
                 ignored: Sequence[str] = ()) -> Iterator[tuple[str, ET.Element, At]]:
        """Yield the children to read, with their places; refuse any unknown one.

        Parameters
        ----------
        element : xml.etree.ElementTree.Element
            The parent.
        at : At
            Its place.
        read : sequence of str
            The tags of the children to yield (``ssd:Component``).
        ignored : sequence of str
            Tags of children that are skipped (graphical information).

        Yields
        ------
        tuple of (str, Element, At)
            Each child's tag, the child and its place, in document order.

        Raises
        ------
        ConfigError
            A child of another tag (comments and processing instructions are skipped).
        """
        counts: dict[str, int] = {}
        for child in element:
            if not isinstance(child.tag, str):  # a comment or processing instruction
                continue
            tag = self.tag(child)
            counts[tag] = counts.get(tag, 0) + 1
            label = self.label(child) if child.get("name") is not None \
                or tag not in self.counted else f"{tag}[{counts[tag]}]"
            place = at.child(label)
            if tag in ignored:
                continue
            if tag not in read:
                raise place.error("not supported")
            yield tag, child, place

    def annotations(self, element: ET.Element, at: At) -> Iterator[tuple[str, ET.Element, At]]:
        """Yield ``(type, annotation, place)`` of each ``ssc:Annotation`` of ``ssd:Annotations``.

        The place names the annotation by its type (``ssc:Annotation 'org.openmodelica'``).
        """
        for _, note, place in self.children(element, at, ("ssc:Annotation",)):
            attrs = attributes(note, place, ("type",))
            kind = required(attrs, "type", place)
            yield kind, note, At(place.file, f"{place.where} {kind!r}")


#: The namespaces of the SSP 1.0 standard by the prefixes it uses, and its elements without
#: a name: how the import names an SSD's elements
SSP_VOCABULARY = Vocabulary({
    "http://ssp-standard.org/SSP1/SystemStructureDescription": "ssd",
    "http://ssp-standard.org/SSP1/SystemStructureCommon": "ssc",
    "http://ssp-standard.org/SSP1/SystemStructureParameterValues": "ssv",
    "http://ssp-standard.org/SSP1/SystemStructureParameterMapping": "ssm",
    "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary": "ssb",
}, ("ssd:Connection", "ssv:Parameter", "ssm:MappingEntry"))


def attributes(element: ET.Element, at: At, allowed: Sequence[str]) -> Mapping[str, str]:
    """Return the element's attributes; refuse one that is not ``allowed`` for it.

    Attributes of other namespaces (``{URI}name``) are extensions and are ignored.

    Raises
    ------
    ConfigError
        ``attribute 'x' not supported``, at the element.
    """
    for name in element.attrib:
        if not name.startswith("{") and name not in allowed:
            raise at.error(f"attribute {name!r} not supported")
    return element.attrib


def required(attrs: Mapping[str, str], name: str, at: At) -> str:
    """Return attribute ``name`` of the element at ``at``; refuse it missing or blank."""
    value = attrs.get(name)
    if value is None or not value.strip():
        raise at.error(f"attribute {name!r} is required")
    return value


def double(text: str, at: At, what: str) -> float:
    """Read attribute ``what`` of the element at ``at`` as an ``xs:double``."""
    text = text.strip()
    if not _DOUBLE_RE.fullmatch(text):
        raise at.attr(what).error("must be a number (xs:double)", text)
    return float(text.replace("INF", "inf"))


def boolean(text: str, at: At, what: str) -> bool:
    """Read attribute ``what`` of the element at ``at`` as an ``xs:boolean``."""
    text = text.strip()
    if text not in ("true", "false", "1", "0"):
        raise at.attr(what).error("must be true or false", text)
    return text in ("true", "1")
