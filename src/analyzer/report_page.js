// The script of both HTML reports (src/analyzer/html_page.hpp). The page reads without
// it; this only enhances: sortable and filterable tables, a row's detail on a click, and
// a zoomable dygraphs view of time plots that carry their data.
(function () {
  'use strict';

  function cellKey(row, index) {
    var cell = row.cells[index];
    if (!cell) return null;
    var v = cell.getAttribute('data-sort');
    return v === null || v === '' ? null : v;
  }

  function sortTable(table, index, numeric, descending) {
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var ka = cellKey(a, index), kb = cellKey(b, index);
      if (ka === null && kb === null) return 0;
      if (ka === null) return 1;   // blanks last either way
      if (kb === null) return -1;
      // Text by code unit, ignoring case: the same order everywhere (no locale).
      var la = ka.toLowerCase(), lb = kb.toLowerCase();
      var c = numeric ? parseFloat(ka) - parseFloat(kb) : (la < lb ? -1 : la > lb ? 1 : 0);
      return descending ? -c : c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  }

  function setUpTable(table) {
    var heads = table.tHead ? table.tHead.rows[0].cells : [];
    Array.prototype.forEach.call(heads, function (th, index) {
      th.classList.add('sortable');
      th.setAttribute('tabindex', '0');
      var activate = function () {
        var descending = th.getAttribute('aria-sort') === 'ascending';
        Array.prototype.forEach.call(heads, function (h) { h.removeAttribute('aria-sort'); });
        th.setAttribute('aria-sort', descending ? 'descending' : 'ascending');
        sortTable(table, index, th.getAttribute('data-type') === 'number', descending);
      };
      th.addEventListener('click', activate);
      th.addEventListener('keydown', function (e) { if (e.key === 'Enter') activate(); });
    });
    var filter = document.getElementById(table.id + '-filter');
    if (filter) {
      filter.hidden = false;
      filter.addEventListener('input', function () {
        var needle = filter.value.toLowerCase();
        Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {
          r.hidden = needle !== '' && r.textContent.toLowerCase().indexOf(needle) < 0;
        });
      });
    }
    var panel = document.getElementById(table.id + '-detail');
    Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {
      var detail = r.getAttribute('data-detail');
      if (!detail || !panel) return;
      r.classList.add('clickable');
      r.addEventListener('click', function (e) {
        if (e.target.tagName === 'A') return;
        var source = document.getElementById(detail);
        if (!source) return;
        Array.prototype.forEach.call(table.tBodies[0].rows, function (o) { o.classList.remove('selected'); });
        r.classList.add('selected');
        panel.innerHTML = '';
        var copy = source.cloneNode(true);
        copy.removeAttribute('id');
        panel.appendChild(copy);
        panel.hidden = false;
      });
    });
  }

  function setUpZoom(script) {
    if (typeof Dygraph === 'undefined') return;
    var plot = document.getElementById(script.getAttribute('data-plot'));
    if (!plot) return;
    var data = JSON.parse(script.textContent);
    var button = document.createElement('button');
    button.type = 'button';
    button.className = 'zoom';
    button.textContent = 'zoom';
    plot.appendChild(button);
    var view = null;
    button.addEventListener('click', function () {
      if (view) {
        view.remove();
        view = null;
        button.textContent = 'zoom';
        return;
      }
      view = document.createElement('div');
      view.className = 'dygraph';
      plot.appendChild(view);
      var rows = data.rows.map(function (r) { return r.map(function (v) { return v === null ? NaN : v; }); });
      new Dygraph(view, rows, {
        labels: data.labels, xlabel: data.xlabel, ylabel: data.ylabel, width: 880, height: 300,
        connectSeparatedPoints: true, legend: 'always', labelsSeparateLines: false
      });
      button.textContent = 'close zoom';
    });
  }

  document.addEventListener('DOMContentLoaded', function () {
    Array.prototype.forEach.call(document.querySelectorAll('table.sortable'), setUpTable);
    Array.prototype.forEach.call(document.querySelectorAll('script.zoom-data'), setUpZoom);
  });
})();
