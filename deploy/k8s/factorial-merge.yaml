# The step after deploy/k8s/factorial-job.yaml: joins /results/shard-0 …
# shard-(N-1) into /results/merged, runs the confirmation on fresh seed
# sets and writes /results/merged/FACTORIAL.md, as one unsharded run would.
#
#   kubectl wait --for=condition=complete --timeout=24h job/umwelt-factorial
#   kubectl apply -f deploy/k8s/factorial-merge.yaml
#   kubectl wait --for=condition=complete --timeout=2h job/umwelt-factorial-merge
apiVersion: batch/v1
kind: Job
metadata:
  name: umwelt-factorial-merge
  labels:
    app.kubernetes.io/name: umwelt-factorial
spec:
  completions: 1
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: umwelt-factorial-merge
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: merge
          image: umwelt:latest
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARDS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              set -e; dirs=; i=0;
              while [ "$i" -lt "$SHARDS" ]; do dirs="$dirs /results/shard-$i"; i=$((i + 1)); done;
              rm -rf /results/merged;
              exec umwelt merge --out /results/merged $dirs
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
          volumeMounts:
            - name: results
              mountPath: /results
            - name: tmp
              mountPath: /tmp
            # The confirmation runs sweeps and gnuplot: a writable directory.
            - name: work
              mountPath: /var/lib/umwelt
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: umwelt-factorial-results
        - name: tmp
          emptyDir: {}
        - name: work
          emptyDir: {}
