// MathJax settings for pymdownx.arithmatex (generic mode): \(...\) inline, \[...\] display.
// The renderer is the copy shipped in vendor/mathjax (tex-svg-full: every TeX extension built in,
// SVG output), so nothing is loaded from the network.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
    enableMenu: false,
  },
  loader: { load: [] },
  svg: { fontCache: "global" },
};

document$.subscribe(() => {
  MathJax.typesetPromise();
});
