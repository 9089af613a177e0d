// Leaflet in the building frame: CRS.Simple with latitude = building y and
// longitude = building x (metres). At zoom z a pixel is 2^-z m, the tile
// pyramid of GET .../tiles/{z}/{x}/{y}.png (docs/api.md, "Tiles").
import {blobUrl, errorText} from './api.js';

export const PALETTE = ['#d62728', '#1f77b4', '#2ca02c', '#9467bd', '#ff7f0e',
                        '#17becf', '#8c564b', '#e377c2'];

export function leaflet() {
  if (!window.L) {
    throw new Error('Leaflet did not load: run `npm ci` in web/ on the server ' +
                    '(scripts/test does) and reload');
  }
  return window.L;
}

export function buildingMap(element) {
  const L = leaflet();
  const map = L.map(element, {
    crs: L.CRS.Simple,
    minZoom: -2,
    maxZoom: 9,
    zoomSnap: 0.5,
    attributionControl: false,
  });
  map.setView([0, 0], 3);
  L.control.scale({metric: true, imperial: false, maxWidth: 150}).addTo(map);
  return map;
}

// [x, y] building metres -> Leaflet LatLng.
export function ll(x, y) {
  return leaflet().latLng(y, x);
}

// A tile layer whose tiles are fetched with the bearer token.
export function authTileLayer(template, options = {}, onError) {
  const L = leaflet();
  const Layer = L.TileLayer.extend({
    createTile(coords, done) {
      const img = document.createElement('img');
      img.alt = '';
      img.setAttribute('role', 'presentation');
      const url = this.getTileUrl(coords);
      blobUrl(url).then((u) => {
        img.onload = () => { URL.revokeObjectURL(u); done(null, img); };
        img.onerror = () => { URL.revokeObjectURL(u); done(new Error('bad tile image'), img); };
        img.src = u;
      }).catch((e) => {
        if (onError) onError(e);
        done(e, img);
      });
      return img;
    },
  });
  return new Layer(template, Object.assign({
    tileSize: 256, minNativeZoom: 0, maxNativeZoom: 12, minZoom: -2, maxZoom: 9,
    noWrap: true, keepBuffer: 1,
  }, options));
}

export function geoJsonLayer(data, style, pointToLayer) {
  const L = leaflet();
  return L.geoJSON(data, {
    style,
    pointToLayer: pointToLayer || ((f, latlng) => L.circleMarker(latlng, {radius: 4})),
  });
}

export function polyline(points, style) {
  return leaflet().polyline(points.map(([x, y]) => ll(x, y)), style);
}

// A QR landmark: a square marker with its text.
export function landmarkLayer(geojson) {
  const L = leaflet();
  return L.geoJSON(geojson, {
    pointToLayer: (f, latlng) => L.circleMarker(latlng, {
      radius: 6, color: '#000', weight: 1.5, fillColor: '#ffd400', fillOpacity: 0.95,
    }).bindTooltip(f.properties.text, {direction: 'top'}),
  });
}

export function legendControl(html, position = 'bottomright') {
  const L = leaflet();
  const c = L.control({position});
  c.onAdd = () => {
    const div = L.DomUtil.create('div', 'map-legend');
    div.innerHTML = html;
    L.DomEvent.disableClickPropagation(div);
    return div;
  };
  return c;
}

export function fitTo(map, layers) {
  const L = leaflet();
  let bounds = null;
  for (const layer of layers) {
    if (!layer || !layer.getBounds) continue;
    const b = layer.getBounds();
    if (!b.isValid()) continue;
    bounds = bounds ? bounds.extend(b) : L.latLngBounds(b.getSouthWest(), b.getNorthEast());
  }
  // Not animated: a page left mid-animation would leave Leaflet a removed map.
  if (bounds) map.fitBounds(bounds.pad(0.1), {animate: false});
}

export {errorText};
