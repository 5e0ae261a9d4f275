"""Parser for LTL in Spot/Owl syntax, plus the paper's glyphs.

Precedence, loosest first (Spot's): ``-> <->`` (right-assoc), ``|``, ``^``, ``&``,
``U R W M`` (right-assoc), then the prefix operators ``! X F G``. As in Spot, an
identifier starting with F, G or X that is not followed by a digit is that operator
applied to the rest, so ``GFa`` is ``G F a`` while ``X1`` is an atom.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ltlrl.errors import LtlrlError
from ltlrl.logic import formula as fm
from ltlrl.logic.formula import Formula


class LTLSyntaxError(LtlrlError, ValueError):
    """A formula that does not parse; ``position`` is a 0-based character offset."""

    def __init__(self, text: str, position: int, message: str):
        self.text = text
        self.position = position
        self.message = message
        super().__init__(f"{message} at position {position + 1}: {_excerpt(text, position)}")


def _excerpt(text: str, pos: int) -> str:
    return f"{text[:pos]}\u2192{text[pos:]}" if text else "(empty formula)"


@dataclass(frozen=True)
class _Tok:
    kind: str  # "atom", "op", "(", ")", "const", "end"
    value: str
    pos: int


# Multi-character symbols first so that the longest match wins.
_SYMBOLS = [
    ("<->", "<->"),
    ("<=>", "<->"),
    ("->", "->"),
    ("=>", "->"),
    ("[]", "G"),
    ("<>", "F"),
    ("&&", "&"),
    ("||", "|"),
    ("/\\", "&"),
    ("\\/", "|"),
    ("!", "!"),
    ("~", "!"),
    ("&", "&"),
    ("|", "|"),
    ("^", "^"),
    ("(", "("),
    (")", ")"),
    ("\u00ac", "!"),
    ("\u2227", "&"),
    ("\u2228", "|"),
    ("\u2192", "->"),
    ("\u2194", "<->"),
    ("\u25ef", "X"),
    ("\u25cb", "X"),
    ("\u25c7", "F"),
    ("\u22c4", "F"),
    ("\u25a1", "G"),
    ("\u2295", "^"),
    ("\u22a4", "true"),
    ("\u22a5", "false"),
]
_WORDS = {
    "true": "true",
    "false": "false",
    "1": "true",
    "0": "false",
    "U": "U",
    "R": "R",
    "W": "W",
    "M": "M",
    "V": "R",
    "xor": "^",
    "X": "X",
    "F": "F",
    "G": "G",
}


def _is_ident_start(ch: str) -> bool:
    return ch.isalpha() or ch == "_"


def _is_ident_char(ch: str) -> bool:
    return ch.isalnum() or ch in "_."


def tokenize(text: str) -> list[_Tok]:
    toks: list[_Tok] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch.isspace():
            i += 1
            continue
        if ch == '"':
            j = i + 1
            buf = []
            while j < n and text[j] != '"':
                if text[j] == "\\" and j + 1 < n:
                    j += 1
                buf.append(text[j])
                j += 1
            if j >= n:
                raise LTLSyntaxError(text, i, "unterminated quoted atom: expected a closing '\"'")
            if not buf:
                raise LTLSyntaxError(text, i, "empty quoted atom: expected a non-empty name")
            toks.append(_Tok("atom", "".join(buf), i))
            i = j + 1
            continue
        for sym, val in _SYMBOLS:
            if text.startswith(sym, i):
                kind = "const" if val in ("true", "false") else ("op" if val not in "()" else val)
                toks.append(_Tok(kind, val, i))
                i += len(sym)
                break
        else:
            if ch in "01" and not (i + 1 < n and _is_ident_char(text[i + 1])):
                toks.append(_Tok("const", _WORDS[ch], i))
                i += 1
            elif _is_ident_start(ch):
                if ch in "FGX" and not (i + 1 < n and text[i + 1].isdigit()):
                    toks.append(_Tok("op", ch, i))  # Spot: GFa is G F a
                    i += 1
                    continue
                j = i + 1
                while j < n and _is_ident_char(text[j]):
                    j += 1
                word = text[i:j]
                keyword = _WORDS.get(word)
                if keyword is None:
                    toks.append(_Tok("atom", word, i))
                elif keyword in ("true", "false"):
                    toks.append(_Tok("const", keyword, i))
                else:
                    toks.append(_Tok("op", keyword, i))
                i = j
            else:
                raise LTLSyntaxError(
                    text,
                    i,
                    f"unexpected character {ch!r}: expected an atom, a constant, "
                    "an operator or a parenthesis",
                )
    toks.append(_Tok("end", "", n))
    return toks


# Binary operator levels, loosest first; True marks right-associative levels.
_LEVELS: list[tuple[tuple[str, ...], bool]] = [
    (("->", "<->"), True),
    (("|",), False),
    (("^",), False),
    (("&",), False),
    (("U", "R", "W", "M"), True),
]
_BINARY: dict[str, Callable[[Formula, Formula], Formula]] = {
    "->": fm.Implies,
    "<->": fm.Equiv,
    "|": fm.Or,
    "^": fm.Xor,
    "&": fm.And,
    "U": fm.U,
    "R": fm.R,
    "W": fm.W,
    "M": fm.M,
}
_PREFIX = {"!": fm.Not, "X": fm.X, "F": fm.F, "G": fm.G}


class _Parser:
    def __init__(self, text: str):
        self.text = text
        self.toks = tokenize(text)
        self.i = 0

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        t = self.toks[self.i]
        self.i += 1
        return t

    def fail(self, tok: _Tok, expected: str):
        found = "end of input" if tok.kind == "end" else repr(tok.value)
        raise LTLSyntaxError(self.text, tok.pos, f"expected {expected}, found {found}")

    def parse(self) -> Formula:
        if self.peek().kind == "end":
            raise LTLSyntaxError(self.text, 0, "expected a formula, found end of input")
        f = self.binary(0)
        tok = self.peek()
        if tok.kind != "end":
            self.fail(tok, "a binary operator or end of input")
        return f

    def binary(self, level: int) -> Formula:
        if level == len(_LEVELS):
            return self.prefix()
        ops, right_assoc = _LEVELS[level]
        left = self.binary(level + 1)
        if right_assoc:
            tok = self.peek()
            if tok.kind == "op" and tok.value in ops:
                self.take()
                right = self.binary(level)
                return _BINARY[tok.value](left, right)
            return left
        while True:
            tok = self.peek()
            if not (tok.kind == "op" and tok.value in ops):
                return left
            self.take()
            left = _BINARY[tok.value](left, self.binary(level + 1))

    def prefix(self) -> Formula:
        tok = self.take()
        if tok.kind == "op" and tok.value in _PREFIX:
            return _PREFIX[tok.value](self.prefix())
        if tok.kind == "atom":
            return fm.ap(tok.value)
        if tok.kind == "const":
            return fm.tt if tok.value == "true" else fm.ff
        if tok.kind == "(":
            f = self.binary(0)
            close = self.take()
            if close.kind != ")":
                self.fail(close, "')' or a binary operator")
            return f
        self.fail(tok, "an atom, a constant, '(' or a prefix operator (! X F G)")
        raise AssertionError  # unreachable


def parse(text: str | Formula) -> Formula:
    """Parse an LTL formula; a ``Formula`` is returned unchanged."""
    if isinstance(text, Formula):
        return text
    if not isinstance(text, str):
        raise TypeError(f"expected a formula string, got {type(text).__name__}")
    return _Parser(text).parse()
