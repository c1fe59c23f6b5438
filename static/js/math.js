// KaTeX rendering (vendored in /static/vendor/katex, loaded as a classic script before the modules).

const OPTIONS = {throwOnError: false, strict: "ignore", output: "htmlAndMathml"};

/** Render display math; a bad formula shows KaTeX's red source text, never an exception. */
export function renderDisplay(latex, element) {
  renderMath(latex, element, true);
}

export function renderInline(latex, element) {
  renderMath(latex, element, false);
}

function renderMath(latex, element, displayMode) {
  if (!window.katex) {
    element.textContent = latex;  // KaTeX failed to load: the source is still readable
    return;
  }
  window.katex.render(latex, element, {...OPTIONS, displayMode});
}
