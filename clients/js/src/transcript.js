// Word transcripts as the server's corpus reads them: Praat TextGrid (long and short text
// formats; the tier named "words", else the first interval tier), TSV (`start<TAB>end<TAB>word`,
// an optional header line, or commas) and JSON (`[{word|text, start, end}]` or `{words: [...]}`).
// Silence and noise labels are dropped; words come sorted by start. Errors name the line.

const NON_WORDS = new Set(['', 'sil', 'sp', 'spn', '<eps>', '<sil>', '<sp>', '<spn>', '<unk>']);
export const isNonWord = (text) => NON_WORDS.has(text.trim().toLowerCase());

class TranscriptError extends Error {
  constructor(name, line, message) {
    super(`${name}:${line}: ${message}`);
    this.name = 'TranscriptError';
    this.line = line;
  }
}

/** Words `[{text, start, end}]` from a transcript's text, by its file name's extension. */
export function parseTranscript(fileName, text) {
  const ext = fileName.split('.').pop().toLowerCase();
  text = text.replace(/^\uFEFF/, '');
  let entries;
  if (ext === 'textgrid') entries = textGrid(fileName, text);
  else if (ext === 'tsv' || ext === 'csv' || ext === 'txt') entries = tsv(fileName, text);
  else if (ext === 'json') entries = json(fileName, text);
  else throw new TranscriptError(fileName, 1, 'not a transcript (expected .TextGrid, .tsv or .json)');
  const words = [];
  for (const { line, text: t, start, end } of entries) {
    if (!Number.isFinite(start) || !Number.isFinite(end) || start < 0 || end < start) {
      throw new TranscriptError(fileName, line, `a word from ${start} to ${end} s: times must be finite, non-negative, start <= end`);
    }
    if (!isNonWord(t)) words.push({ text: t.trim(), start, end });
  }
  return words.sort((a, b) => a.start - b.start || a.end - b.end);
}

function tsv(name, text) {
  const out = [];
  let seen = false;
  text.split('\n').forEach((raw, i) => {
    const row = raw.replace(/\r$/, '');
    if (!row.trim()) return;
    const first = !seen;
    seen = true;
    let fields;
    if (row.includes('\t')) fields = row.split('\t');
    else if (row.includes(',')) {
      const [a, b, ...rest] = row.split(',');
      fields = [a, b, rest.join(',')];
    } else fields = row.trim().split(/\s+/);
    const start = toNumber(fields[0]);
    const end = toNumber(fields[1]);
    if (start === null || end === null) {
      if (first) return;
      throw new TranscriptError(name, i + 1, `expected start<TAB>end<TAB>word in seconds, found ${JSON.stringify(row)}`);
    }
    out.push({ line: i + 1, text: (fields[2] ?? '').trim(), start, end });
  });
  return out;
}

function toNumber(field) {
  if (field === undefined || field.trim() === '') return null;
  const v = Number(field.trim());
  return Number.isNaN(v) ? null : v;
}

function json(name, text) {
  let value;
  try {
    value = JSON.parse(text);
  } catch (e) {
    throw new TranscriptError(name, 1, `not JSON: ${e.message}`);
  }
  const items = Array.isArray(value) ? value : value?.words;
  if (!Array.isArray(items)) throw new TranscriptError(name, 1, 'expected a JSON list of words or an object with a "words" list');
  return items.map((w, i) => {
    const t = w?.word ?? w?.text;
    if (typeof t !== 'string' || typeof w.start !== 'number' || typeof w.end !== 'number') {
      throw new TranscriptError(name, 1, `word ${i + 1}: expected {"word" or "text": string, "start": number, "end": number}`);
    }
    return { line: 1, text: t, start: w.start, end: w.end };
  });
}

/** TextGrid values in order (strings, numbers, flags), skipping the long format's labels. */
function tokens(name, text) {
  const out = [];
  const re = /"((?:[^"]|"")*)"|(<exists>|<absent>)|(!.*$)|([^\s"]+)/gm;
  let line = 1;
  let last = 0;
  let m;
  while ((m = re.exec(text))) {
    for (let i = last; i < m.index; i += 1) if (text[i] === '\n') line += 1;
    last = m.index;
    if (m[1] !== undefined) out.push({ str: m[1].replace(/""/g, '"'), line });
    else if (m[2]) out.push({ flag: m[2] === '<exists>', line });
    else if (m[3]) continue;
    else {
      const word = m[4];
      const n = Number(word);
      if (!Number.isNaN(n)) out.push({ num: n, line });
      else if (/^(=|\[\]:?|\[\d+\]:?|:|size|xmin|xmax|tiers\?|item|intervals|points|class|name|text|mark|number|time|File|type|Object|ooTextFile|TextGrid)$/i.test(word.replace(/[=:]$/, ''))) continue;
      else if (/^[a-z]+\??$|^\[\d*\]:?$|^=$/i.test(word)) continue;
      else throw new TranscriptError(name, line, `unexpected ${JSON.stringify(word)}`);
    }
    for (let i = last; i < re.lastIndex; i += 1) if (text[i] === '\n') line += 1;
    last = re.lastIndex;
  }
  return out;
}

function textGrid(name, text) {
  if (text.trimStart().startsWith('ooBinaryFile')) throw new TranscriptError(name, 1, 'binary TextGrid: save it from Praat as a text file');
  const ts = tokens(name, text);
  let i = 0;
  const take = (what, kind) => {
    const t = ts[i++];
    if (!t || !(kind in t)) throw new TranscriptError(name, t?.line ?? ts.at(-1)?.line ?? 1, `expected ${what}`);
    return t[kind];
  };
  if (take('the file type "ooTextFile"', 'str') !== 'ooTextFile') throw new TranscriptError(name, 1, 'file type is not "ooTextFile"');
  if (take('the object class "TextGrid"', 'str') !== 'TextGrid') throw new TranscriptError(name, 1, 'object class is not "TextGrid"');
  take("the TextGrid's xmin", 'num');
  take("the TextGrid's xmax", 'num');
  if (!take('<exists> or <absent>', 'flag')) return [];
  const tierCount = take('the number of tiers', 'num');
  const tiers = [];
  for (let k = 1; k <= tierCount; k += 1) {
    const cls = take(`the class of tier ${k}`, 'str');
    const tierName = take(`the name of tier ${k}`, 'str');
    take(`the xmin of tier ${k}`, 'num');
    take(`the xmax of tier ${k}`, 'num');
    const n = take(`the size of tier ${k}`, 'num');
    if (cls === 'IntervalTier') {
      const entries = [];
      for (let j = 0; j < n; j += 1) {
        const line = ts[i]?.line ?? 1;
        const start = take(`the xmin of interval ${j + 1}`, 'num');
        const end = take(`the xmax of interval ${j + 1}`, 'num');
        entries.push({ line, start, end, text: take(`the text of interval ${j + 1}`, 'str') });
      }
      tiers.push({ name: tierName, entries });
    } else if (cls === 'TextTier') {
      for (let j = 0; j < n; j += 1) {
        take(`the time of point ${j + 1}`, 'num');
        take(`the mark of point ${j + 1}`, 'str');
      }
    } else throw new TranscriptError(name, 1, `tier class ${JSON.stringify(cls)}, expected "IntervalTier" or "TextTier"`);
  }
  const chosen = tiers.find((t) => t.name.trim().toLowerCase() === 'words') ?? tiers[0];
  if (!chosen) throw new TranscriptError(name, 1, 'TextGrid has no interval tier');
  return chosen.entries;
}
