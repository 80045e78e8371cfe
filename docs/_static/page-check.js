// Marks the page once everything has loaded: data-images (count), data-broken-images
// (images that did not load) and data-math (typeset MathJax elements). Read by the
// headless-browser check of the documentation build; harmless for readers.
window.addEventListener("load", () => {
  const root = document.documentElement;
  const images = Array.from(document.images);
  root.dataset.images = images.length;
  root.dataset.brokenImages = images.filter((i) => !(i.complete && i.naturalWidth > 0)).length;
  const done = () => { root.dataset.math = document.querySelectorAll("mjx-container").length; };
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    MathJax.startup.promise.then(done);
  } else {
    done();
  }
});
