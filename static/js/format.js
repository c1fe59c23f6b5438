// Number formatting for the numbers panel and the banner: 4 significant digits, stable width.

const ZERO = 5e-13;

export function formatNumber(value) {
  if (value === null || value === undefined) return "—";
  if (typeof value !== "number" || Number.isNaN(value)) return String(value);
  if (!Number.isFinite(value)) return value > 0 ? "∞" : "−∞";
  if (Math.abs(value) < ZERO) return "0";
  const magnitude = Math.abs(value);
  const text = magnitude >= 1e5 || magnitude < 1e-3 ? value.toExponential(2) : value.toPrecision(4);
  return stripZeros(text);
}

/** 1.000 → 1, 0.8000 → 0.8, 5.00e-4 → 5e-4: exact values read as such. */
function stripZeros(text) {
  return text.replace(/(\.\d*?)0+(?=$|e)/, "$1").replace(/\.(?=$|e)/, "");
}

/** A short reading for prose (the banner): two significant digits, no trailing zeros. */
export function formatBrief(value) {
  if (typeof value !== "number" || !Number.isFinite(value)) return formatNumber(value);
  return Math.abs(value) < ZERO ? "0" : String(Number(value.toPrecision(2)));
}

/** A value read back from a number box or URL: finite number, else null. */
export function parseNumber(text) {
  if (typeof text === "number") return Number.isFinite(text) ? text : null;
  const trimmed = String(text).trim().replace("−", "-");  // a minus sign pasted from typeset text
  if (trimmed === "") return null;
  const value = Number(trimmed);
  return Number.isFinite(value) ? value : null;
}
