// Typesets the math of the pages: pymdownx.arithmatex (generic mode) writes it as \( ... \) inside
// span.arithmatex and \[ ... \] inside div.arithmatex; KaTeX (docs/javascripts/katex/) renders those
// elements in place. Material's document$ emits each page once it is shown.
(function () {
  function render(root) {
    root.querySelectorAll(".arithmatex").forEach(function (el) {
      renderMathInElement(el, {
        delimiters: [
          { left: "\\(", right: "\\)", display: false },
          { left: "\\[", right: "\\]", display: true },
        ],
      });
    });
  }
  if (typeof document$ !== "undefined") {
    document$.subscribe(function (page) { render(page.body); });
  } else {
    document.addEventListener("DOMContentLoaded", function () { render(document.body); });
  }
})();
