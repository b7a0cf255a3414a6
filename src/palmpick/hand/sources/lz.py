"""LZString.decompressFromBase64 (lz-string 1.x), the encoding of leapjs-playback's `.lz` recordings.

The PyPI `lzstring` package gives the same output but takes ~15x longer (4-7 s for a 1 MB recording),
because it reads the stream one bit at a time through Python objects. Here the base64 text becomes one
string of '0'/'1' first; a code of n bits is then one slice. lz-string reads the bits of each 6-bit
character from the most significant one and assembles a code least-significant bit first, so a code is
the reversed slice. tests/test_hand_replay.py checks byte identity with the decoded files and `lzstring`.
"""

from __future__ import annotations

_B64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/"
_BITS = {c: format(i, "06b") for i, c in enumerate(_B64)}


class LZError(ValueError):
    pass


def decompress_from_base64(text: str) -> str:
    try:
        bits = "".join(_BITS[c] for c in text.strip().rstrip("="))
    except KeyError as exc:
        raise LZError(f"not base64: character {exc.args[0]!r}") from None
    pos = 0

    def read(n: int) -> int:
        nonlocal pos
        chunk = bits[pos : pos + n]
        pos += n
        if len(chunk) < n:
            raise LZError("truncated LZ-string data")
        return int(chunk[::-1], 2)

    first = read(2)  # 0: an 8-bit character follows, 1: a 16-bit one, 2: end of stream
    if first == 2:
        return ""
    if first == 3:
        raise LZError("bad first code")
    w = chr(read(8 if first == 0 else 16))
    dictionary = ["", "", "", w]  # codes 0..2 are the control codes
    result = [w]
    enlarge_in, num_bits = 4, 3
    while True:
        code = read(num_bits)
        if code == 2:
            return "".join(result)
        if code < 2:
            dictionary.append(chr(read(8 if code == 0 else 16)))
            code = len(dictionary) - 1
            enlarge_in -= 1
            if enlarge_in == 0:
                enlarge_in, num_bits = 1 << num_bits, num_bits + 1
        if code < len(dictionary):
            entry = dictionary[code]
        elif code == len(dictionary):
            entry = w + w[0]  # the KwKwK case of LZW
        else:
            raise LZError(f"code {code} beyond the dictionary ({len(dictionary)})")
        result.append(entry)
        dictionary.append(w + entry[0])
        enlarge_in -= 1
        w = entry
        if enlarge_in == 0:
            enlarge_in, num_bits = 1 << num_bits, num_bits + 1
