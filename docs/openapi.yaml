openapi: 3.0.3
info:
  title: rfsurvey HTTP API
  version: "1"
  description: |
    The map server of rfsurvey (`rfsurvey serve`). docs/api.md explains the
    model, the error codes, the tus upload protocol and durability, with curl
    examples. Every route needs `Authorization: Bearer <token>` except the web
    viewer's files (`/` and `/web/{path}`, `x-scopes: [public]`); the scopes
    each route admits are listed under `x-scopes` (admin is always admitted).
    Every error response is an `Error` body. tests/server_api_test.cc checks
    that the paths and methods here are exactly the server's routes.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []

paths:
  /api/v1/health:
    get:
      summary: Liveness and version
      x-scopes: [any]
      responses:
        "200":
          description: The server is up
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /healthz:
    get:
      summary: Liveness for load balancers and systemd; public, no token
      description: 200 whenever the process answers HTTP. The body says nothing but the status.
      x-scopes: [public]
      security: []
      responses:
        "200":
          description: The process answers
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Probe"}
  /readyz:
    get:
      summary: Readiness (the database and the data directory answer); public, no token
      description: |
        200 when a pooled database connection answers at the schema version
        this build knows and the data directory's frames/ and spool/ are
        writable; 503 (with Retry-After) otherwise. The reason goes to the
        server log, never into the answer.
      x-scopes: [public]
      security: []
      responses:
        "200":
          description: Ready to serve
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Probe"}
        "503":
          description: Not ready (`{"status":"unavailable"}`)
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Probe"}
  /metrics:
    get:
      summary: Prometheus metrics (text exposition format 0.0.4)
      x-scopes: [analyst]
      responses:
        "200":
          description: rfs_http_requests_total, rfs_http_request_duration_seconds, rfs_http_requests_in_flight, rfs_upload_bytes_total, rfs_uploads_total, rfs_jobs
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}

  /api/v1/uploads:
    options:
      summary: tus discovery (Tus-Version, Tus-Extension, Tus-Max-Size, Tus-Checksum-Algorithm)
      x-scopes: [any]
      responses:
        "204":
          description: What the server supports
          headers:
            Tus-Version: {schema: {type: string, example: "1.0.0"}}
            Tus-Extension: {schema: {type: string, example: "creation,checksum,termination,expiration"}}
            Tus-Max-Size: {schema: {type: integer}}
            Tus-Checksum-Algorithm: {schema: {type: string, example: "sha1,sha256"}}
    post:
      summary: Create an upload (tus creation)
      x-scopes: [upload]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
        - name: Upload-Length
          in: header
          required: true
          schema: {type: integer, minimum: 1}
        - name: Upload-Metadata
          in: header
          required: true
          description: "tus metadata; must carry `filename` and `sha256` (hex SHA-256 of the whole bundle), each base64-encoded"
          schema: {type: string, example: "filename c3VydmV5LnRhcg==,sha256 ZTNiMGM0..."}
      responses:
        "201":
          description: Created; Location is the upload's URL
          headers:
            Location: {schema: {type: string, example: /api/v1/uploads/5f0c9a8e2b7d4c1e9a0b3c4d5e6f7a8b}}
            Upload-Expires: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Upload"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "412": {$ref: "#/components/responses/TusVersion"}
        "413": {$ref: "#/components/responses/TooLarge"}
    get:
      summary: List uploads (an uploader sees its own)
      x-scopes: [upload, analyst]
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Offset"}
        - {name: state, in: query, schema: {type: string, enum: [receiving, complete, failed, expired]}}
        - {name: sha256, in: query, schema: {type: string}}
      responses:
        "200":
          description: Uploads, newest first
          content:
            application/json:
              schema:
                type: object
                properties:
                  uploads: {type: array, items: {$ref: "#/components/schemas/Upload"}}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/v1/uploads/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string, pattern: "^[0-9a-f]{32}$"}}
    head:
      summary: The upload's offset (tus core)
      x-scopes: [upload, analyst]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
      responses:
        "200":
          description: Upload-Offset, Upload-Length, Upload-Metadata, Upload-Expires (while receiving), Rfs-Job (once complete); no body
        "404": {$ref: "#/components/responses/NotFound"}
        "410": {$ref: "#/components/responses/Gone"}
        "412": {$ref: "#/components/responses/TusVersion"}
    patch:
      summary: Append a chunk at Upload-Offset (tus core + checksum)
      x-scopes: [upload]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
        - {name: Upload-Offset, in: header, required: true, schema: {type: integer}}
        - name: Upload-Checksum
          in: header
          description: "`sha1 <base64>` or `sha256 <base64>` of this chunk"
          schema: {type: string}
      requestBody:
        required: true
        content:
          application/offset+octet-stream:
            schema: {type: string, format: binary}
      responses:
        "204":
          description: Stored and synced. Upload-Offset is the new offset; on the last chunk Rfs-Job names the ingest job
          headers:
            Upload-Offset: {schema: {type: integer}}
            Upload-Expires: {schema: {type: string}}
            Rfs-Job: {schema: {type: integer}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "410": {$ref: "#/components/responses/Gone"}
        "412": {$ref: "#/components/responses/TusVersion"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "423": {$ref: "#/components/responses/Locked"}
        "460": {$ref: "#/components/responses/ChecksumMismatch"}
        "503": {$ref: "#/components/responses/Unavailable"}
    delete:
      summary: Terminate an unfinished upload (tus termination)
      x-scopes: [upload]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
      responses:
        "204": {description: Deleted with its bytes}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "423": {$ref: "#/components/responses/Locked"}
    get:
      summary: The upload as JSON, with its ingest job and survey id
      x-scopes: [upload, analyst]
      responses:
        "200":
          description: The upload
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Upload"}
        "404": {$ref: "#/components/responses/NotFound"}

  /api/v1/surveys:
    get:
      summary: List surveys, oldest ingest first
      x-scopes: [analyst]
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Offset"}
      responses:
        "200":
          description: One page
          content:
            application/json:
              schema:
                type: object
                properties:
                  surveys: {type: array, items: {$ref: "#/components/schemas/Survey"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
                  next_offset: {type: integer, nullable: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/v1/surveys/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: A survey with its stream summaries and manifest
      x-scopes: [analyst]
      responses:
        "200":
          description: The survey
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SurveyDetail"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      summary: Delete a survey with its streams and runs (frame objects are shared by content and stay)
      x-scopes: [admin]
      responses:
        "204": {description: Deleted}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/surveys/{id}/runs:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: The survey's runs, oldest first
      x-scopes: [analyst]
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Offset"}
      responses:
        "200":
          description: Runs
          content:
            application/json:
              schema:
                type: object
                properties:
                  survey_id: {type: string}
                  runs: {type: array, items: {$ref: "#/components/schemas/Run"}}
                  limit: {type: integer}
                  offset: {type: integer}
        "404": {$ref: "#/components/responses/NotFound"}

  /api/v1/jobs:
    get:
      summary: List jobs, newest first (an uploader sees the jobs of its uploads)
      x-scopes: [upload, analyst]
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Offset"}
        - {name: state, in: query, schema: {type: string, enum: [queued, running, done, failed, cancelled]}}
        - {name: kind, in: query, schema: {type: string}}
      responses:
        "200":
          description: One page
          content:
            application/json:
              schema:
                type: object
                properties:
                  jobs: {type: array, items: {$ref: "#/components/schemas/Job"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
  /api/v1/jobs/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
    get:
      summary: A job, with live progress when it runs
      x-scopes: [upload, analyst]
      responses:
        "200":
          description: The job
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      summary: Cancel a job
      x-scopes: [analyst]
      responses:
        "200":
          description: It was queued and is now cancelled
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "202":
          description: It is running; its worker stops it at its next check (cancel_requested is true)
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}

  /api/v1/runs:
    post:
      summary: Create a run from a pipeline spec (validated before it is queued)
      x-scopes: [analyst]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/RunSpec"}
      responses:
        "201":
          description: The run, queued with its job
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Run"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "422": {$ref: "#/components/responses/UnknownVariant"}
  /api/v1/runs/compare:
    get:
      summary: Compare 2 to 8 runs side by side (their effective specs)
      x-scopes: [analyst]
      parameters:
        - {name: ids, in: query, required: true, schema: {type: string, example: "3,4"}}
      responses:
        "200":
          description: The runs and where their specs differ
          content:
            application/json:
              schema:
                type: object
                properties:
                  runs: {type: array, items: {$ref: "#/components/schemas/Run"}}
                  same_survey: {type: boolean}
                  differences:
                    type: array
                    items:
                      type: object
                      properties:
                        path: {type: string, description: JSON pointer into the spec}
                        values: {type: array, items: {}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/runs/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
    get:
      summary: A run with its job
      x-scopes: [analyst]
      responses:
        "200":
          description: The run
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Run"}
        "404": {$ref: "#/components/responses/NotFound"}

  /api/v1/runs/{id}/trajectory:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
      - {name: frame, in: query, schema: {type: string, enum: [map, building], default: map}}
      - {name: format, in: query, schema: {type: string, enum: [tum, csv, json], default: tum}}
    get:
      summary: A run's trajectory (TUM text, CSV, or JSON rows [t_ns, x_m, y_m, theta_rad, source])
      x-scopes: [analyst]
      responses:
        "200":
          description: The trajectory; the text formats state the frame in their "#" header lines
          content:
            text/plain: {schema: {type: string}}
            text/csv: {schema: {type: string}}
            application/json: {schema: {type: object}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/runs/{id}/artifacts/{name}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
      - {name: name, in: path, required: true, schema: {type: string}}
    get:
      summary: One of a run's outputs (trajectory.png, map.pgm, map.yaml, cloud.ply, graph.g2o, ...)
      x-scopes: [analyst]
      responses:
        "200":
          description: The artifact's bytes with its media type
          content:
            application/octet-stream: {schema: {type: string, format: binary}}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/variants:
    get:
      summary: The pipeline variants this server runs, with the survey streams each reads (inputs) and their options (name, type, unit, default, bounds or choices, description; input_default -1 where -1 takes the scan source's value)
      x-scopes: [analyst]
      responses:
        "200":
          description: The variants
          content:
            application/json:
              schema:
                type: object
                properties:
                  variants:
                    type: array
                    items:
                      type: object
                      properties:
                        name: {type: string}
                        description: {type: string}
                        inputs: {type: array, items: {type: string, enum: [commands, odometry, odometry_pose, wheel_encoders, frames, scans, groundtruth, landmarks]}}
                        options:
                          type: array
                          items:
                            type: object
                            required: [name, type, default, description]
                            properties:
                              name: {type: string}
                              type: {type: string, enum: [number, integer, boolean, string]}
                              unit: {type: string}
                              default: {}
                              min: {type: number}
                              max: {type: number}
                              choices: {type: array, items: {type: string}}
                              input_default: {type: number}
                              description: {type: string}
  /api/v1/surveys/{id}/groundtruth:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: format, in: query, schema: {type: string, enum: [tum, csv, json], default: tum}}
    get:
      summary: A survey's ground-truth trajectory
      x-scopes: [analyst]
      responses:
        "200":
          description: The ground truth
          content:
            text/plain: {schema: {type: string}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}

  /api/v1/fingerprint-maps:
    get:
      summary: The fingerprint maps (through the server's FingerprintTileSource; 501 until one is plugged in)
      x-scopes: [analyst]
      responses:
        "200":
          description: The maps, without their AP lists
          content:
            application/json:
              schema:
                type: object
                properties:
                  fingerprint_maps: {type: array, items: {$ref: "#/components/schemas/FingerprintMap"}}
                  total: {type: integer}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "501": {$ref: "#/components/responses/NotImplemented"}
    post:
      summary: Build a fingerprint map from a finished run's trajectory and its survey's WiFi scans (a fingerprint-map job)
      x-scopes: [analyst]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [run_id]
              properties:
                run_id: {type: integer}
                name: {type: string, maxLength: 200}
                options:
                  type: object
                  description: "site_spacing_m (1), window_s (10), min_scans_per_site (3), max_pose_gap_s (2), histogram.bin_width_db (2), histogram.max_snr_db (80), histogram.default_noise_floor_dbm (-100), frame (auto|building|map)"
      responses:
        "202":
          description: The map row (state queued) and its job
          content:
            application/json:
              schema:
                type: object
                properties:
                  fingerprint_map: {$ref: "#/components/schemas/FingerprintMapRecord"}
                  job: {type: object, properties: {id: {type: integer}, url: {type: string}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/fingerprint-maps/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: One fingerprint map with its APs and the heatmap legend (dBm colour stops)
      x-scopes: [analyst]
      responses:
        "200":
          description: The map
          content:
            application/json:
              schema: {$ref: "#/components/schemas/FingerprintMap"}
        "404": {$ref: "#/components/responses/NotFound"}
        "501": {$ref: "#/components/responses/NotImplemented"}
  /api/v1/fingerprint-maps/{id}/sites.geojson:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: bssid, in: query, description: "only the sites that heard this AP, with its mean, std and samples", schema: {type: string}}
    get:
      summary: The map's fingerprint sites as GeoJSON Points in the building frame (metres)
      x-scopes: [analyst]
      responses:
        "200":
          description: A FeatureCollection
          content:
            application/geo+json:
              schema: {$ref: "#/components/schemas/FeatureCollection"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "501": {$ref: "#/components/responses/NotImplemented"}
  /api/v1/fingerprint-maps/{id}/aps/{bssid}/tiles/{z}/{x}/{y}.png:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: bssid, in: path, required: true, schema: {type: string, example: "aa:bb:cc:dd:ee:ff"}}
      - {$ref: "#/components/parameters/TileZ"}
      - {$ref: "#/components/parameters/TileX"}
      - {$ref: "#/components/parameters/TileY"}
    get:
      summary: One AP's signal heatmap tile (interpolated site means, transparent where there is no data)
      x-scopes: [analyst]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200": {$ref: "#/components/responses/Tile"}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "501": {$ref: "#/components/responses/NotImplemented"}
  /api/v1/fingerprint-maps/combine:
    post:
      summary: Combine fingerprint maps of one floor into a new map (weighted by age or chosen weights)
      x-scopes: [analyst]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [maps]
              properties:
                maps: {type: array, minItems: 2, maxItems: 32, items: {type: string}}
                name: {type: string}
                weighting: {type: string, enum: [age, chosen]}
                weights: {type: array, items: {type: number, minimum: 0}}
                half_life_days: {type: number}
                merge_radius_m: {type: number}
      responses:
        "201":
          description: The combined map, ready at once
          content:
            application/json:
              schema:
                type: object
                properties:
                  fingerprint_map: {$ref: "#/components/schemas/FingerprintMapRecord"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/v1/fingerprint-maps/{id}/changes:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}, description: the later map}
      - {name: before, in: query, required: true, schema: {type: string}, description: the earlier map}
      - {name: shift_threshold_db, in: query, schema: {type: number, default: 6}}
    get:
      summary: What changed between two surveys' maps (APs that appeared, vanished or shifted in mean RSSI)
      x-scopes: [analyst]
      responses:
        "200":
          description: The change report
          content:
            application/json:
              schema:
                type: object
                properties:
                  before: {type: string}
                  after: {type: string}
                  matched_pairs: {type: integer}
                  aps_compared: {type: integer}
                  text: {type: string}
                  changes:
                    type: array
                    items:
                      type: object
                      properties:
                        bssid: {type: string}
                        ssid: {type: string}
                        kind: {type: string, enum: [appeared, vanished, shifted]}
                        rms_shift_db: {type: number}
                        median_shift_db: {type: number}
                        pairs_before: {type: integer}
                        pairs_after: {type: integer}
                        pairs_both: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/locate:
    post:
      summary: Where the readings were taken, in which building and on which floor (KL-divergence kernel regression by default; kNN, Horus and Sorensen kNN baselines)
      x-scopes: [locate, analyst]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              description: "either readings (grouped into scans by t) or scans; map defaults to the newest map"
              properties:
                map: {type: string}
                map_id: {type: string}
                method: {type: string, enum: [kl, knn, wknn, horus, sorensen], default: kl}
                device: {type: string, minLength: 1, maxLength: 128, pattern: "^[!-.0-~]+$", description: "the phone that sends the query: the server learns its levels online and corrects its next queries"}
                align_offset: {type: boolean, default: false, description: "remove the query's own level offset first"}
                readings:
                  type: array
                  minItems: 1
                  maxItems: 20000
                  items:
                          type: object
                          required: [bssid, rssi_dbm]
                          properties:
                            bssid: {type: string, example: "aa:bb:cc:dd:ee:ff"}
                            rssi_dbm: {type: number, minimum: -150, maximum: 0}
                            noise_dbm: {type: number, minimum: -150, maximum: 0}
                            t: {type: number, description: "scan time, seconds; readings with one t form one scan"}
                scans:
                  type: array
                  minItems: 1
                  maxItems: 600
                  items:
                    type: object
                    required: [readings]
                    properties:
                      t_ns: {type: integer}
                      readings:
                        type: array
                        items:
                            type: object
                            required: [bssid, rssi_dbm]
                            properties:
                              bssid: {type: string, example: "aa:bb:cc:dd:ee:ff"}
                              rssi_dbm: {type: number, minimum: -150, maximum: 0}
                              noise_dbm: {type: number, minimum: -150, maximum: 0}
                              t: {type: number, description: "scan time, seconds; readings with one t form one scan"}
      responses:
        "200":
          description: The estimate
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Location"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/track:
    post:
      summary: Tracking mode, successive windows of one device smoothed over time (one estimate per window)
      x-scopes: [locate, analyst]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [windows]
              properties:
                map: {type: string}
                method: {type: string, enum: [kl, knn, wknn, horus, sorensen], default: kl}
                speed_mps: {type: number, minimum: 0, maximum: 50, default: 1.5}
                device: {type: string, minLength: 1, maxLength: 128}
                align_offset: {type: boolean, default: false}
                windows:
                  type: array
                  minItems: 1
                  maxItems: 2000
                  items:
                    type: object
                    description: a /locate body without map and method
      responses:
        "200":
          description: One estimate per window, in order
          content:
            application/json:
              schema:
                type: object
                properties:
                  estimates: {type: array, items: {$ref: "#/components/schemas/Location"}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/devices/{device}/calibration:
    parameters:
      - {name: device, in: path, required: true, schema: {type: string, minLength: 1, maxLength: 128}}
    get:
      summary: A device's calibration as its queries taught it (the identity for a device never seen)
      x-scopes: [locate, analyst]
      responses:
        "200":
          description: The calibration
          content:
            application/json:
              schema:
                type: object
                properties:
                  calibration: {$ref: "#/components/schemas/Calibration"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
    delete:
      summary: Forget what a device's queries taught
      x-scopes: [locate, analyst]
      responses:
        "204": {description: Forgotten}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}

  /api/v1/tiles:
    get:
      summary: The tile pyramid (tile size, zoom range, metres per pixel at each zoom, heatmap legend)
      x-scopes: [analyst]
      responses:
        "200":
          description: docs/api.md "Tiles"
          content:
            application/json:
              schema: {type: object}
  /api/v1/runs/{id}/tiles/{z}/{x}/{y}.png:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
      - {$ref: "#/components/parameters/TileZ"}
      - {$ref: "#/components/parameters/TileX"}
      - {$ref: "#/components/parameters/TileY"}
    get:
      summary: A tile of the run's occupancy grid (artifacts map.pgm + map.yaml) in the building frame
      x-scopes: [analyst]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200": {$ref: "#/components/responses/Tile"}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/runs/{id}/trajectory.geojson:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer}}
      - {name: tolerance_mm, in: query, description: "Ramer-Douglas-Peucker tolerance; 0 keeps every pose", schema: {type: integer, minimum: 0, maximum: 1000, default: 10}}
    get:
      summary: The run's trajectory as a GeoJSON LineString in the building frame, with its placement
      x-scopes: [analyst]
      responses:
        "200":
          description: A FeatureCollection of one LineString; properties name the placement (registered, aligned or map) and building_T_map
          content:
            application/geo+json:
              schema: {$ref: "#/components/schemas/FeatureCollection"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/surveys/{id}/landmarks.geojson:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: The survey's QR landmarks as GeoJSON Points in the building frame
      x-scopes: [analyst]
      responses:
        "200":
          description: A FeatureCollection; properties id, text, theta_rad, size_m
          content:
            application/geo+json:
              schema: {$ref: "#/components/schemas/FeatureCollection"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/surveys/{id}/frames:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {$ref: "#/components/parameters/Limit"}
      - {$ref: "#/components/parameters/Offset"}
      - {name: step, in: query, description: "every step-th frame (by index)", schema: {type: integer, minimum: 1, default: 1}}
    get:
      summary: The survey's camera frames (index, time, image URL)
      x-scopes: [analyst]
      responses:
        "200":
          description: "{survey_id, frames: [{index, t_ns, rgb_name, rgb_url}], total, step, limit, offset}"
          content:
            application/json:
              schema: {type: object}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/surveys/{id}/frames/{index}/rgb:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: index, in: path, required: true, schema: {type: integer, minimum: 0}}
      - {name: width, in: query, description: "0: the stored image; 16-4096: a JPEG scaled down to this width", schema: {type: integer, default: 0}}
    get:
      summary: A frame's RGB image from the frame store (ETag is its SHA-256)
      x-scopes: [analyst]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: The image
          content:
            image/jpeg: {schema: {type: string, format: binary}}
            image/png: {schema: {type: string, format: binary}}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/v1/surveys/{id}/wifi:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: from_ns, in: query, schema: {type: integer}}
      - {name: to_ns, in: query, schema: {type: integer}}
      - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 5000, default: 200}}
    get:
      summary: The survey's WiFi scans in [from_ns, to_ns] (a held-out window for the locate panel)
      x-scopes: [analyst]
      responses:
        "200":
          description: "{survey_id, scans: [{t_ns, readings: [{bssid, ssid, freq_mhz, rssi_dbm, noise_dbm}]}], limit, truncated}"
          content:
            application/json:
              schema: {type: object}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}

  /:
    get:
      summary: The web viewer (web/app/index.html); public, no token
      x-scopes: [public]
      security: []
      responses:
        "200":
          description: HTML
          content:
            text/html: {schema: {type: string}}
        "304": {$ref: "#/components/responses/NotModified"}
        "404": {$ref: "#/components/responses/NotFound"}
  /web/{path}:
    parameters:
      - {name: path, in: path, required: true, description: "a path under the viewer's app/ (slashes allowed), or vendor/leaflet/... for Leaflet's dist/ files", schema: {type: string}}
    get:
      summary: The viewer's files (ES modules, CSS, Leaflet); public, no token
      x-scopes: [public]
      security: []
      responses:
        "200":
          description: The file, with a weak ETag and Cache-Control no-cache
        "304": {$ref: "#/components/responses/NotModified"}
        "404": {$ref: "#/components/responses/NotFound"}

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: "`rfsurvey token create --scope upload|analyst|locate|admin --name NAME --data DIR`"
  parameters:
    TusResumable:
      name: Tus-Resumable
      in: header
      required: true
      schema: {type: string, enum: ["1.0.0"]}
    Limit:
      name: limit
      in: query
      schema: {type: integer, minimum: 1, maximum: 1000, default: 50}
    Offset:
      name: offset
      in: query
      schema: {type: integer, minimum: 0, default: 0}
    TileZ:
      name: z
      in: path
      required: true
      description: "zoom 0-12: a pixel is 2^-z m"
      schema: {type: integer, minimum: 0, maximum: 12}
    TileX:
      name: x
      in: path
      required: true
      description: "column: building x in [x, x+1) * 256 * 2^-z m; |x| < 2^(z+4)"
      schema: {type: integer}
    TileY:
      name: y
      in: path
      required: true
      description: "row, growing towards -y: building y in (-(y+1), -y] * 256 * 2^-z m; |y| < 2^(z+4)"
      schema: {type: integer}
    IfNoneMatch:
      name: If-None-Match
      in: header
      schema: {type: string}
  responses:
    Tile:
      description: "A 256 x 256 RGBA PNG (transparent off the data), with ETag and Cache-Control: private, no-cache"
      headers:
        ETag: {schema: {type: string}}
        Cache-Control: {schema: {type: string}}
      content:
        image/png: {schema: {type: string, format: binary}}
    NotModified:
      description: "The ETag matched If-None-Match: no body"
    BadRequest:
      description: "invalid_argument"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unauthorized:
      description: "unauthorized: no bearer token, or an unknown or revoked one"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Forbidden:
      description: "forbidden: the token's scope may not use this route"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotFound:
      description: "not_found"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Conflict:
      description: "conflict, or offset_mismatch for a PATCH at the wrong offset (details.expected is the server's)"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Gone:
      description: "upload_expired or upload_failed"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TusVersion:
      description: "unsupported_tus_version: Tus-Resumable is not 1.0.0"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TooLarge:
      description: "payload_too_large"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    UnsupportedMediaType:
      description: "unsupported_media_type"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    UnknownVariant:
      description: "unknown_variant: details.registered lists the variants this server has"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Locked:
      description: "upload_locked: another request is writing to this upload"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    ChecksumMismatch:
      description: "checksum_mismatch: details.scope is chunk (the chunk was discarded) or upload (the whole bundle failed its SHA-256; the upload failed)"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotImplemented:
      description: "not_implemented"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Unavailable:
      description: "unavailable: the database stayed busy; retry after Retry-After"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
  schemas:
    FingerprintMapRecord:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        survey_id: {type: string}
        run_id: {type: [integer, "null"]}
        frame: {type: string, enum: [building, map]}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        job_id: {type: [integer, "null"]}
        site_count: {type: integer}
        ap_count: {type: integer}
        version: {type: string}
        created_at: {type: string}
        statistics: {type: object}
        url: {type: string}
    Location:
      type: object
      properties:
        map_id: {type: string}
        method: {type: string}
        position:
          type: object
          properties:
            x_m: {type: number}
            y_m: {type: number}
            frame: {type: string, enum: [building, map]}
        building: {type: [string, "null"], description: "the map's name of the building"}
        building_confidence: {type: number, description: "share of the evidence for the building (1 in a map of one)"}
        floor: {type: [integer, "null"]}
        floor_confidence: {type: number, description: "share of the evidence for the floor within the building"}
        uncertainty_m: {type: number, description: weighted spread of the places behind the estimate}
        latitude_deg: {type: number, description: when the survey is georeferenced}
        longitude_deg: {type: number}
        top_matches:
          type: array
          items:
            type: object
            properties:
              x_m: {type: number}
              y_m: {type: number}
              building: {type: [string, "null"]}
              floor: {type: [integer, "null"]}
              score: {type: number}
              weight: {type: number}
        scans: {type: integer}
        aps_heard: {type: integer}
        aps_unknown: {type: integer}
        calibration: {$ref: "#/components/schemas/Calibration"}
    Calibration:
      type: object
      description: "a device's level correction: it reads -60 + gain (rssi + 60) + offset_db for the survey scanner's rssi"
      properties:
        device: {type: string}
        offset_db: {type: number}
        gain: {type: number}
        calibrated: {type: boolean}
        queries: {type: integer}
        pairs: {type: integer}
        gain_fitted: {type: boolean}
        floor_dbm: {type: [number, "null"]}
    FeatureCollection:
      type: object
      description: "GeoJSON (RFC 7946) whose coordinates are building-frame metres [x, y], not WGS84; `frame: building` says so"
      properties:
        type: {type: string, enum: [FeatureCollection]}
        frame: {type: string, enum: [building]}
        features: {type: array, items: {type: object}}
    FingerprintMap:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        survey_id: {type: string}
        run_id: {type: integer, nullable: true}
        building: {type: string}
        floor: {type: string}
        site_count: {type: integer}
        ap_count: {type: integer}
        version: {type: string}
        created_at: {type: string}
        url: {type: string}
        aps:
          type: array
          description: only in GET /api/v1/fingerprint-maps/{id}
          items:
            type: object
            properties:
              bssid: {type: string}
              ssid: {type: string}
              site_count: {type: integer}
              min_rssi_dbm: {type: number}
              max_rssi_dbm: {type: number}
              tiles: {type: string}
        legend:
          type: object
          properties:
            unit: {type: string}
            min_dbm: {type: number}
            max_dbm: {type: number}
            stops: {type: array, items: {type: object, properties: {dbm: {type: number}, color: {type: string}}}}
            radius_m: {type: number}
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, details, request_id]
          properties:
            code: {type: string, example: offset_mismatch}
            message: {type: string}
            details: {type: object}
            request_id: {type: string}
    Probe:
      type: object
      properties:
        status: {type: string, enum: [ok, ready, unavailable]}
    Health:
      type: object
      properties:
        status: {type: string, example: ok}
        version: {type: string}
        commit: {type: string}
        schema_version: {type: integer}
        tls: {type: boolean}
        uptime_s: {type: number}
    Upload:
      type: object
      properties:
        id: {type: string}
        url: {type: string}
        filename: {type: string}
        length: {type: integer}
        offset: {type: integer}
        sha256: {type: string}
        state: {type: string, enum: [receiving, complete, failed, expired]}
        status:
          type: string
          enum: [receiving, queued, ingesting, ingested, failed, cancelled, expired]
          description: The upload and its ingest job in one word
        survey_id: {type: string, nullable: true}
        error: {type: object, nullable: true}
        created_at: {type: string, format: date-time}
        expires_at: {type: string, format: date-time, nullable: true}
        completed_at: {type: string, format: date-time, nullable: true}
        job: {allOf: [{$ref: "#/components/schemas/Job"}], nullable: true}
    Job:
      type: object
      properties:
        id: {type: integer}
        url: {type: string}
        kind: {type: string, example: ingest}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        progress: {type: number, minimum: 0, maximum: 1}
        stage: {type: string}
        attempts: {type: integer}
        max_attempts: {type: integer}
        cancel_requested: {type: boolean}
        params: {type: object}
        result: {type: object, nullable: true}
        error:
          type: object
          nullable: true
          properties:
            code: {type: string, example: invalid_bundle}
            message: {type: string}
            details: {type: object}
        created_at: {type: string, format: date-time}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        heartbeat_at: {type: string, format: date-time, nullable: true}
    Survey:
      type: object
      properties:
        id: {type: string}
        url: {type: string}
        robot_id: {type: string}
        building: {type: string}
        floor: {type: string}
        start_time_ns: {type: integer}
        end_time_ns: {type: integer}
        duration_s: {type: number}
        frame_count: {type: integer}
        odometry_count: {type: integer}
        wifi_scan_count: {type: integer}
        distinct_bssids: {type: integer}
        landmark_count: {type: integer}
        scan_count: {type: integer}
        distance_m: {type: number}
        has_groundtruth: {type: boolean}
        bundle_sha256: {type: string}
        bundle_bytes: {type: integer}
        ingested_at: {type: string, format: date-time}
    SurveyDetail:
      allOf:
        - {$ref: "#/components/schemas/Survey"}
        - type: object
          properties:
            manifest: {type: object}
            streams:
              type: object
              properties:
                odometry: {type: integer}
                odometry_poses: {type: integer}
                wheel_encoders: {type: integer}
                commands: {type: integer}
                frames: {type: integer}
                wifi_scans: {type: integer}
                wifi_readings: {type: integer}
                distinct_bssids: {type: integer}
                sonar: {type: integer}
                scans: {type: integer}
                groundtruth: {type: integer}
                landmarks: {type: integer}
    RunSpec:
      type: object
      additionalProperties: false
      required: [survey_id, variant]
      properties:
        survey_id: {type: string}
        variant: {type: string, description: A registered pipeline variant}
        options: {type: object}
        seed: {type: integer, minimum: 0, default: 0}
    Run:
      type: object
      properties:
        id: {type: integer}
        url: {type: string}
        survey_id: {type: string}
        variant: {type: string}
        spec: {type: object, description: The effective spec (variant, options with defaults, seed)}
        seed: {type: integer}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        job_id: {type: integer, nullable: true}
        job: {$ref: "#/components/schemas/Job"}
        created_at: {type: string, format: date-time}
        finished_at: {type: string, format: date-time, nullable: true}
        source_run: {type: integer, nullable: true, description: The run a derived variant (+qr) started from}
        code_version: {type: string, description: rfsurvey version and git commit that computed the results}
        summary: {type: object, description: "The variant's own summary (steps, sources, timings)"}
        metrics:
          type: object
          description: >-
            Against the survey's ground truth, when it has one: ate_map (SE(2)-aligned ATE of the map-frame
            trajectory: rmse, mean, median, max in metres, final_heading_error_deg, final_position_error_m),
            ate_origin (the same trajectory placed by its first pose only: the error of the run from a
            known start), ate_building (no alignment, when the run has a building-frame trajectory), rpe_1m (translation_m
            and rotation_deg statistics over 1 m of travel).
        artifacts:
          type: array
          items:
            type: object
            properties:
              name: {type: string}
              media_type: {type: string}
              size_bytes: {type: integer}
              url: {type: string}
